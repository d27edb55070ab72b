"""mvbench synth: the real on-disk layouts, loader round trip, exact truth, occlusion, determinism."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cv2")

from mvbench.datasets import load_dataset  # noqa: E402
from mvbench.errors import OutputExistsError, UsageError  # noqa: E402
from mvbench.synth.render import random_appearance  # noqa: E402
from mvbench.synth.scene import (MARKER, RING_GRID, Tracks, make_rig, read_id_mask, read_truth_frame,  # noqa: E402
                           simulate_people, synth)
from mvbench.grid import MULTIVIEWX_GRID, WILDTRACK_GRID  # noqa: E402


@pytest.fixture(scope="module")
def wt(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("synth") / "wt"
    synth(root, rig="wildtrack", frames=4, people=16, outside=6, seed=3, image_format="png")
    return root


@pytest.fixture(scope="module")
def mvx(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("synth") / "mvx"
    synth(root, rig="multiviewx", frames=3, people=14, outside=5, seed=1, image_format="png")
    return root


def _all_files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


# ---- layouts ---------------------------------------------------------------------------------
def test_wildtrack_layout_is_the_real_one(wt):
    cal = wt / "calibrations"
    names = ["CVLab1", "CVLab2", "CVLab3", "CVLab4", "IDIAP1", "IDIAP2", "IDIAP3"]
    for n in names:
        assert (cal / "intrinsic_zero" / f"intr_{n}.xml").is_file()
        assert (cal / "intrinsic_original" / f"intr_{n}.xml").is_file()
        text = (cal / "extrinsic" / f"extr_{n}.xml").read_text()
        assert "<rvec>" in text and "<tvec>" in text and "type_id" not in text  # bare nodes
    assert sorted(p.name for p in (wt / "annotations_positions").iterdir()) == \
        ["00000000.json", "00000005.json", "00000010.json", "00000015.json"]
    assert sorted(p.name for p in (wt / "annotations_positions_outside").iterdir()) == \
        ["00000000_all.json", "00000005_all.json", "00000010_all.json", "00000015_all.json"]  # Wildtrack+: MvCHM's
    for v in range(1, 8):
        assert (wt / "Image_subsets" / f"C{v}" / "00000005.png").is_file()
    marker = json.loads((wt / MARKER).read_text())
    assert marker["kind"] == "wildtrack" and marker["image_size"] == [480, 270]
    assert marker["grid"] == WILDTRACK_GRID.to_dict()
    assert marker["seed"] == 3 and marker["args"]["frames"] == 4 and "mvbench_version" in marker


def test_wildtrack_tvec_is_written_in_centimetres(wt):
    from mvbench.calibration import read_extrinsics
    ds = load_dataset(wt)
    for cam in ds.cameras:
        _, t_file = read_extrinsics(wt / "calibrations" / "extrinsic" / f"extr_{cam.name}.xml", unit=1.0)
        assert np.allclose(t_file * 0.01, cam.t)
        assert np.abs(t_file).max() > 100  # centimetres, not metres


def test_multiviewx_layout_is_the_real_one(mvx):
    cal = mvx / "calibrations"
    for i in range(1, 7):
        assert (cal / "intrinsic" / f"intr_Camera{i}.xml").is_file()
        assert 'type_id="opencv-matrix"' in (cal / "extrinsic" / f"extr_Camera{i}.xml").read_text()
    assert sorted(p.name for p in (mvx / "annotations_positions").iterdir()) == ["00000.json", "00001.json", "00002.json"]
    assert sorted(p.name for p in (mvx / "Image_subsets" / "C1").iterdir()) == ["0000.png", "0001.png", "0002.png"]
    assert json.loads((mvx / MARKER).read_text())["grid"] == MULTIVIEWX_GRID.to_dict()


def test_annotations_are_in_the_real_schema(wt):
    recs = json.loads((wt / "annotations_positions" / "00000005.json").read_text())
    assert recs and all(set(r) == {"personID", "positionID", "views"} for r in recs)
    for r in recs:
        assert [v["viewNum"] for v in r["views"]] == list(range(7))
        for v in r["views"]:
            b = [v["xmin"], v["ymin"], v["xmax"], v["ymax"]]
            assert all(isinstance(x, int) for x in b)
            assert b == [-1, -1, -1, -1] or (0 <= b[0] <= b[2] < 480 and 0 <= b[1] <= b[3] < 270)
    outs = json.loads((wt / "annotations_positions_outside" / "00000005_all.json").read_text())
    assert [e["cam_id"] for e in outs] == list(range(1, 8))
    for e in outs:
        for o in e["outsiders"]:   # Wildtrack+ as MvCHM's loader reads it: world points in cm
            assert set(o) == {"outside_id", "standing_point_2d", "standing_point_world", "xmin", "ymin", "xmax", "ymax"}
            assert not WILDTRACK_GRID.contains(np.array(o["standing_point_world"][:2]) * 0.01)


# ---- the loaders read it as the rig's kind ------------------------------------------------------
def test_loaders_read_it_as_the_rigs_kind(wt, mvx, tmp_path):
    a, b = load_dataset(wt), load_dataset(mvx)
    assert a.kind == "wildtrack+" and a.n_views == 7 and a.frames == [0, 5, 10, 15]
    assert b.kind == "multiviewx+" and b.n_views == 6 and b.frames == [0, 1, 2]
    assert all(c.image_size == (480, 270) for c in a.cameras + b.cameras)
    assert a.has_images and a.load_image(5, 0).shape == (270, 480, 3)
    assert a.summary()["synthetic"] is True
    synth(tmp_path / "plain", rig="multiviewx", frames=1, people=5, outside=0, scale=0.1)
    assert load_dataset(tmp_path / "plain").kind == "multiviewx"


def test_ring_rig_uses_its_own_grid(tmp_path):
    synth(tmp_path / "ring", rig="ring:4", frames=2, people=8, outside=3, scale=0.15)
    ds = load_dataset(tmp_path / "ring")
    assert ds.kind == "multiviewx+" and [c.name for c in ds.cameras] == [f"Camera{i}" for i in range(1, 5)]
    assert ds.grid == RING_GRID
    gt = ds.ground_truth()
    assert len(gt) and RING_GRID.contains(gt[["x", "y"]].to_numpy()).all()


def test_unknown_rig_and_bad_arguments_are_usage_errors(tmp_path):
    with pytest.raises(UsageError):
        make_rig("ring:0")
    with pytest.raises(UsageError):
        make_rig("dome")
    with pytest.raises(UsageError):
        synth(tmp_path / "x", frames=0)
    with pytest.raises(UsageError):
        synth(tmp_path / "x", scale=5)


# ---- exact truth ---------------------------------------------------------------------------------
def test_positions_project_onto_the_truth_standing_points(wt):
    ds = load_dataset(wt)
    n = 0
    for f in ds.frames:
        truth = {p["id"]: p for p in read_truth_frame(wt, f)["people"]}
        for person in ds.people(f):
            t = truth[person.id]
            assert t["inside"] and t["positionID"] == person.position_id
            assert np.allclose(person.xy, t["xy_m"], atol=1e-9)
            for v, cam in enumerate(ds.cameras):
                sp = t["views"][v]["standing_point"]
                uv = cam.project(np.array([[*person.xy, 0.0]]))[0]
                if sp is None:
                    assert not np.isfinite(uv).all()
                    continue
                assert np.hypot(*(uv - sp)) < 1e-3  # far below the required 1 px
                n += 1
    assert n > 100


def test_outside_people_3d_and_2d_match_the_truth(wt):
    ds = load_dataset(wt)
    f = ds.frames[1]
    truth = {p["id"]: p for p in read_truth_frame(wt, f)["people"]}
    outs = json.loads((wt / "annotations_positions_outside" / "00000005_all.json").read_text())
    seen = set()
    for e in outs:
        cam = ds.cameras[e["cam_id"] - 1]
        for o in e["outsiders"]:
            t = truth[o["outside_id"]]
            world_m = np.array(o["standing_point_world"]) * 0.01       # Wildtrack+ writes cm
            assert not t["inside"] and np.allclose(world_m[:2], t["xy_m"])
            uv = cam.project(world_m[None])[0]
            assert np.abs(uv - o["standing_point_2d"]).max() <= 0.5 + 1e-9  # written rounded to whole pixels
            seen.add(o["outside_id"])
    assert len(ds.outside(f)) == len(seen) > 0  # the loader merges a person's views into one


def test_boxes_enclose_the_rendered_person_pixels(wt):
    ds = load_dataset(wt)
    checked = 0
    for f in ds.frames:
        people = {p.id: p for p in ds.people(f)}
        outside = {}
        for e in json.loads((wt / "annotations_positions_outside" / f"{f:08d}_all.json").read_text()):
            for o in e["outsiders"]:
                outside[(o["outside_id"], e["cam_id"] - 1)] = (o["xmin"], o["ymin"], o["xmax"], o["ymax"])
        for v in range(ds.n_views):
            ids = read_id_mask(wt, f, v)
            for pid in np.unique(ids[ids > 0]) - 1:
                rr, cc = np.nonzero(ids == pid + 1)
                if pid in people:
                    b = people[pid].boxes[v]
                    assert b is not None, f"person {pid} has pixels in view {v} but no box"
                    b = (b.xmin, b.ymin, b.xmax, b.ymax)
                else:
                    b = outside[(int(pid), v)]
                assert b[0] <= cc.min() and cc.max() <= b[2] and b[1] <= rr.min() and rr.max() <= b[3]
                checked += 1
            # and no box without a visible pixel
            for pid, p in people.items():
                if p.boxes[v] is not None:
                    assert (ids == pid + 1).any()
    assert checked > 100


def test_box_bottoms_sit_on_the_projected_feet(wt):
    ds = load_dataset(wt)
    from mvbench.calib.reprojection import foot_point_residuals
    r = foot_point_residuals(ds)
    clean = r[~r["clipped"]]
    assert len(clean) > 50
    # the box bottom is the lowest shoe pixel, the foot point is the centre between the feet
    assert clean["err"].median() < 2.0 and abs(clean["dv"].median()) < 2.0


def test_truth_records_heights_occlusion_and_ids(wt):
    ds = load_dataset(wt)
    people = json.loads((wt / "truth" / "people.json").read_text())
    assert [p["id"] for p in people] == list(range(22))
    assert all(1.5 <= p["height_m"] <= 1.95 for p in people)
    frames = [read_truth_frame(wt, f) for f in ds.frames]
    assert all(sorted(p["id"] for p in fr["people"]) == list(range(22)) for fr in frames)  # stable ids
    occ = [v["occlusion"] for fr in frames for p in fr["people"] for v in p["views"] if v["annotated"]]
    assert all(0.0 <= o < 1.0 for o in occ) and max(occ) > 0.3  # some boxes are partly hidden
    tracks = (wt / "truth" / "tracks.csv").read_text().splitlines()
    assert tracks[0] == "frame,id,x,y,inside,positionID,heading,walking" and len(tracks) == 1 + 4 * 22


# ---- occlusion -----------------------------------------------------------------------------------
def _two_people_in_line(rig, cam, dist_a=4.0, dist_b=4.6, b_sideways=False):
    """Person A (tall, broad, facing the camera) and person B (short, narrow) on one viewing ray
    of ``cam``; B faces the camera too, or turns sideways."""
    fwd = cam.R_eff[2, :2] / np.linalg.norm(cam.R_eff[2, :2])
    g = rig.grid
    xy = np.array([cam.center[:2] + dist_a * fwd, cam.center[:2] + dist_b * fwd])
    xy = g.cell_to_xy(g.xy_to_cell(xy))
    heading = np.arctan2(cam.center[1] - xy[:, 1], cam.center[0] - xy[:, 0])
    if b_sideways:
        heading[1] += np.pi / 2
    return Tracks(xy=xy[None], heading=heading[None], phase=np.zeros((1, 2)), stride=np.zeros((1, 2)),
                  walking=np.zeros((1, 2), bool), height=np.array([1.95, 1.5]), width=np.array([0.52, 0.38]),
                  depth=np.array([0.3, 0.22]), look=random_appearance(np.random.default_rng(0), 2),
                  starts_outside=np.zeros(2, bool))


def test_a_person_fully_hidden_behind_another_has_no_box_in_that_view(tmp_path):
    rig = make_rig("wildtrack")
    v = 6  # IDIAP3
    cam = rig.cameras(0.25)[v]
    root = tmp_path / "hidden"
    synth(root, rig="wildtrack", scale=0.25, tracks=_two_people_in_line(rig, cam, 10.0, 10.3, b_sideways=True))
    ds = load_dataset(root)
    people = {p.id: p for p in ds.people(0)}
    assert set(people) == {0, 1}
    truth = {p["id"]: p for p in read_truth_frame(root, 0)["people"]}
    hidden = truth[1]["views"][v]
    assert hidden["pixels"] > 50 and hidden["pixels_visible"] == 0 and hidden["occlusion"] == 1.0
    assert people[1].boxes[v] is None  # fully hidden: no box in that view
    assert people[0].boxes[v] is not None
    assert any(b is not None for b in people[1].boxes)  # it is seen from elsewhere
    ids = read_id_mask(root, 0, v)
    assert not (ids == 2).any() and (ids == 1).any()


def test_nearer_people_win_the_z_buffer(tmp_path):
    rig = make_rig("wildtrack")
    v = 6
    cam = rig.cameras(0.25)[v]
    tr = _two_people_in_line(rig, cam, 4.0, 5.0)
    tr.height[:] = [1.6, 1.9]  # the far one is taller: its head shows above the near one
    root = tmp_path / "partial"
    synth(root, rig="wildtrack", tracks=tr)
    near, far = read_truth_frame(root, 0)["people"]
    assert near["views"][v]["occlusion"] == 0.0
    assert 0.3 < far["views"][v]["occlusion"] < 1.0
    ds = load_dataset(root)
    b_far = ds.people(0)[1].boxes[v]
    assert b_far is not None
    # the 'full' box is the whole silhouette, not just the visible head and shoulders
    assert tuple(far["views"][v]["box_full"]) == (b_far.xmin, b_far.ymin, b_far.xmax, b_far.ymax)
    assert far["views"][v]["box_visible"][3] < far["views"][v]["box_full"][3]


def test_visible_box_mode_writes_the_unoccluded_extent(tmp_path):
    rig = make_rig("wildtrack")
    cam = rig.cameras(0.25)[6]
    tr = _two_people_in_line(rig, cam, 4.0, 5.0)
    tr.height[:] = [1.6, 1.9]
    synth(tmp_path / "vis", rig="wildtrack", tracks=tr, boxes="visible")
    far = read_truth_frame(tmp_path / "vis", 0)["people"][1]["views"][6]
    b = load_dataset(tmp_path / "vis").people(0)[1].boxes[6]
    assert (b.xmin, b.ymin, b.xmax, b.ymax) == tuple(far["box_visible"])


# ---- people ---------------------------------------------------------------------------------------
def test_trajectories_are_smooth_with_stable_ids_and_people_outside():
    rig = make_rig("wildtrack")
    tr = simulate_people(rig, 30, 25, 10, np.random.default_rng(0))
    assert tr.xy.shape == (30, 35, 2)
    step = np.linalg.norm(np.diff(tr.xy, axis=0), axis=2)
    assert step.max() <= 2.0 * 0.5 + 0.05  # at most 2 m/s between frames 0.5 s apart
    inside = WILDTRACK_GRID.contains(tr.xy.reshape(-1, 2)).reshape(30, 35)
    assert inside[:, :25].mean() > 0.97 and not inside[:, 25:].any()
    assert (step[:, :25].mean(0) > 0.2).sum() >= 10  # most inside people walk
    d = np.linalg.norm(tr.xy[:, :, None] - tr.xy[:, None], axis=3) + np.eye(35) * 9
    assert d.min() > 0.3  # nobody walks through anybody
    assert 1.5 <= tr.height.min() and tr.height.max() <= 1.95
    # positions are on the grid's 2.5 cm lattice, so positionIDs are exact
    c = WILDTRACK_GRID.xy_to_cell(tr.xy, rounding=False)
    assert np.abs(c - np.rint(c)).max() < 1e-6


def test_clothing_differs_between_people():
    look = random_appearance(np.random.default_rng(0), 30)
    d = np.linalg.norm(look.shirt[:, None] - look.shirt[None], axis=2) + np.eye(30)
    assert (d.min(1) > 0.02).mean() > 0.9


# ---- determinism and safety ------------------------------------------------------------------------
def test_same_seed_gives_byte_identical_files_and_another_seed_differs(tmp_path):
    kw = dict(rig="multiviewx", frames=2, people=8, outside=3, scale=0.15)
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        synth(tmp_path / name, seed=seed, **kw)
    a, b, c = (_all_files(tmp_path / n) for n in "abc")
    assert a == b
    assert set(a) == set(c)
    differ = [k for k in a if a[k] != c[k]]
    assert any(k.startswith("annotations_positions/") for k in differ)
    assert any(k.startswith("Image_subsets/") for k in differ)


def test_refuses_a_non_empty_folder_it_did_not_make_with_or_without_force(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    for force in (False, True):
        with pytest.raises(OutputExistsError):
            synth(out, frames=1, people=2, outside=0, scale=0.1, force=force)
    assert [p.name for p in out.iterdir()] == ["notes.txt"] and (out / "notes.txt").read_text() == "mine"


def test_force_replaces_an_earlier_synthetic_set_without_leftovers(tmp_path):
    out = tmp_path / "o"
    synth(out, rig="multiviewx", frames=3, people=3, outside=2, scale=0.1)
    with pytest.raises(OutputExistsError):
        synth(out, rig="multiviewx", frames=2, people=3, outside=0, scale=0.1)
    synth(out, rig="multiviewx", frames=2, people=3, outside=0, scale=0.1, force=True)
    assert len(list((out / "annotations_positions").iterdir())) == 2
    assert not (out / "annotations_positions_outside").exists()
    assert load_dataset(out).kind == "multiviewx"


def test_force_never_touches_a_real_dataset(tmp_path):
    out = tmp_path / "real"
    (out / "calibrations").mkdir(parents=True)
    (out / "annotations_positions").mkdir()
    with pytest.raises(OutputExistsError):
        synth(out, frames=1, people=2, outside=0, scale=0.1, force=True)


def test_splits_follow_the_field_last_ten_percent_are_test(tmp_path):
    synth(tmp_path / "s", rig="ring:2", frames=20, people=3, outside=0, scale=0.08)
    ds = load_dataset(tmp_path / "s")
    assert ds.split("test") == [18, 19] and ds.split("train") == list(range(18))
    assert json.loads((tmp_path / "s" / MARKER).read_text())["splits"] == {"train": [0, 17], "test": [18, 19]}


# ---- the command --------------------------------------------------------------------------------------
def test_cli_writes_a_set_and_reports_a_non_empty_folder_as_one_line(tmp_path, capsys):
    from mvbench.cli import main
    out = tmp_path / "cli"
    main(["synth", str(out), "--rig", "ring:3", "--frames", "2", "--people", "4", "--outside", "1",
          "--scale", "0.1", "--quiet"])
    assert "wrote" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        main(["synth", str(out), "--frames", "1"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--force" in err
