"""Wildtrack+ files as MvCHM's own Wildtrack loader reads them.

MvCHM's loader (Jiahao-Ma/MvCHM, lib/data/wildtrack.py, ``load_outside=True``), as read there and
restated below in our own words: for every file ``annotations_positions/<stem>.json`` (sorted by
name) it opens ``annotations_positions_outside/<stem>_all.json``, a JSON list of
``{"cam_id": 1..7, "outsiders": [...]}``; it indexes per-camera tables by ``cam_id`` (so only
1..7 work), skips an outsider whose xmin, ymin, xmax, ymax are all -1, keeps its box with
``standing_point_2d`` appended, and turns ``standing_point_world[:2]`` (centimetres) into grid
cells by ``int((X + 300) / 2.5)``, ``int((Y + 900) / 2.5)`` (keeping the cell only inside
480 x 1440). Any failure in that block (a missing file, a missing key) is swallowed with the
message "Supplementary annotations don't exist." and the frame gets no outside people. It reads
keys by name only, so extra keys (``outside_id``, ``mvbench``) do not matter to it.

The scene: a Wildtrack-layout folder (7 cameras named CVLab1-4, IDIAP1-3, tvec in cm, 8-digit
annotation names, the Wildtrack grid) with people inside and 1-6 m outside the area, whose boxes
come from the simple bodies of test_outside_synth.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mvbench.calibration import read_extrinsics, read_intrinsics, write_camera
from mvbench.cli import main
from mvbench.datasets import load_dataset
from mvbench.errors import DataError, MvbenchError
from mvbench.geometry import Camera, rodrigues
from mvbench.grid import WILDTRACK_GRID
from mvbench.outside.annotate import annotate_outside as annotate_frames
from mvbench.outside.run import annotate_outside
from mvbench.views.detections2d import write_detections2d

from test_outside_synth import IMAGE, sample_people, visible_boxes

CAMERAS = [("CVLab1", (12, -12, 5.0), (3, 4)), ("CVLab2", (-6, 30, 4.0), (3, 12)), ("CVLab3", (14, 20, 4.5), (3, 12)),
           ("CVLab4", (12, -10, 3.0), (3, 2)), ("IDIAP1", (-7, 9, 3.0), (4, 9)), ("IDIAP2", (-3, -14, 3.5), (3, 3)),
           ("IDIAP3", (15, 3, 5.0), (2, 10))]
FRAMES = (0, 5, 10)


def make_wildtrack_scene(root: Path, n_inside=12, n_outside=14, seed=5):
    """A Wildtrack-layout folder without outside files; returns (cameras, detections table with
    every visible person's true box, truth {frame: outside xy (n, 2) m of people seen somewhere})."""
    rng = np.random.default_rng(seed)
    cams = [Camera.look_at(c, (*t, 0.0), 1000.0, image_size=IMAGE, name=n) for n, c, t in CAMERAS]
    for c in cams:
        write_camera(root / "calibrations", c, ("intrinsic_zero", "intrinsic_original"), unit=0.01,
                     extrinsic_style="bare")
    (root / "annotations_positions").mkdir(parents=True)
    rows, truth = [], {}
    for f in FRAMES:
        ins = sample_people(rng, n_inside, True, grid=WILDTRACK_GRID)
        out = sample_people(rng, n_outside, False, taken=ins, grid=WILDTRACK_GRID, band=(1.0, 6.0))
        xy = np.concatenate([ins, out])
        boxes = visible_boxes(cams, xy, rng.uniform(1.6, 1.9, len(xy)), rng.uniform(0, np.pi, len(xy)))
        pid = WILDTRACK_GRID.xy_to_pid(ins)
        recs = []
        for i in range(n_inside):
            views = [{"viewNum": v, **dict(zip(("xmin", "ymin", "xmax", "ymax"),
                                               [-1] * 4 if np.isnan(boxes[i, v, 0]) else map(float, boxes[i, v])))}
                     for v in range(len(cams))]
            recs.append({"personID": i, "positionID": int(pid[i]), "views": views})
        (root / "annotations_positions" / f"{f:08d}.json").write_text(json.dumps(recs))
        for i, v in np.argwhere(~np.isnan(boxes[:, :, 0])):
            rows.append((f, int(v), *map(float, boxes[i, v]), 1.0))
        seen = ~np.all(np.isnan(boxes[n_inside:, :, 0]), axis=1)
        truth[f] = out[seen]
    dets = pd.DataFrame(rows, columns=["frame", "view", "xmin", "ymin", "xmax", "ymax", "score"])
    return cams, dets, truth


def mvchm_read_outside(root: Path) -> dict:
    """Restatement of MvCHM's Wildtrack outside reading: frame stem -> list of
    (cam_id, box (4,), standing point (2,), grid cell (2,) int, cell inside the 480 x 1440 grid);
    None for a frame whose block would fail ("Supplementary annotations don't exist.")."""
    out = {}
    for ann in sorted((root / "annotations_positions").iterdir()):
        stem = ann.name[:-len(".json")]
        try:
            data = json.loads((root / "annotations_positions_outside" / f"{stem}_all.json").read_text())
            rows = []
            for entry in data:
                cam_id = entry["cam_id"]
                if cam_id not in range(1, 8):  # its per-camera tables are keyed 1..7
                    raise KeyError(cam_id)
                for o in entry["outsiders"]:
                    if o["xmax"] == o["ymax"] == o["xmin"] == o["ymin"] == -1:
                        continue
                    box = np.array([o["xmin"], o["ymin"], o["xmax"], o["ymax"]], dtype=float)
                    sp = np.array(o["standing_point_2d"], dtype=float)
                    if sp.shape != (2,):
                        raise ValueError(sp)
                    X, Y = o["standing_point_world"][:2]  # centimetres
                    cell = np.array([(X + 300) / 2.5, (Y + 900) / 2.5]).astype(int)  # truncation, as int()
                    inside = 0 <= cell[0] < 480 and 0 <= cell[1] < 1440
                    rows.append((cam_id, box, sp, cell, inside, np.array(o["standing_point_world"], float)))
            out[stem] = rows
        except (OSError, KeyError, TypeError, ValueError):
            out[stem] = None
    return out


def cell_to_m(cell) -> np.ndarray:
    """A grid cell of the loader back to metres (its corner: -3 m + 2.5 cm * cell)."""
    return np.array([-3.0, -9.0]) + 0.025 * np.asarray(cell, float)


@pytest.fixture(scope="module")
def annotated_scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("wt_plus") / "wt"
    cams, dets, truth = make_wildtrack_scene(root)
    det = root.parent / "dets.csv"
    write_detections2d(det, dets)
    main(["annotate-outside", str(root), "--detections", str(det)])
    ds0 = load_dataset(root)
    proposals = {r.frame: np.array([q.xy for q in r.outside]).reshape(-1, 2)
                 for r in annotate_frames(ds0, pd.read_csv(det))}
    return root, cams, truth, proposals


def test_wildtrack_annotator_writes_all_json_per_annotation_file(annotated_scene):
    root, *_ = annotated_scene
    names = sorted(p.name for p in (root / "annotations_positions_outside").iterdir())
    assert names == [f"{f:08d}_all.json" for f in FRAMES] + ["mvbench_outside_report.json"]


def test_mvchm_wildtrack_loader_finds_every_frame_and_all_seven_cameras(annotated_scene):
    root, *_ = annotated_scene
    read = mvchm_read_outside(root)
    assert sorted(read) == [f"{f:08d}" for f in FRAMES]
    assert all(rows for rows in read.values()), "Supplementary annotations don't exist (or no outsider)"
    for stem in read:
        data = json.loads((root / "annotations_positions_outside" / f"{stem}_all.json").read_text())
        assert [e["cam_id"] for e in data] == list(range(1, 8))


def test_mvchm_wildtrack_loader_recovers_the_proposed_positions_from_centimetres(annotated_scene):
    root, _, truth, proposals = annotated_scene
    for stem, rows in mvchm_read_outside(root).items():
        f = int(stem)
        got = np.array([cell_to_m(r[3]) for r in rows])
        assert not any(r[4] for r in rows)  # outside people lie outside the loader's grid
        # every observation is its proposal's point, to the loader's 2.5 cm cell (truncated towards 0)
        d = np.linalg.norm(got[:, None, :] - proposals[f][None], axis=2).min(axis=1)
        assert d.max() < 0.025 * np.sqrt(2) + 1e-6, (f, d.max())
        # and each proposal is seen by at least one camera entry
        assert np.linalg.norm(proposals[f][:, None, :] - got[None], axis=2).min(axis=1).max() < 0.036


def test_mvchm_wildtrack_loader_positions_match_the_truth(annotated_scene):
    root, _, truth, _ = annotated_scene
    hits = total = 0
    for stem, rows in mvchm_read_outside(root).items():
        got = np.unique(np.array([r[3] for r in rows]), axis=0)
        t = truth[int(stem)]
        d = np.linalg.norm(t[:, None, :] - cell_to_m(got)[None], axis=2).min(axis=1)
        hits += int((d < 0.3).sum())
        total += len(t)
    assert total > 20 and hits >= 0.9 * total, (hits, total)


def test_mvchm_standing_points_are_the_cm_world_points_through_the_cm_calibration(annotated_scene):
    """MvCHM projects with intrinsic_zero's camera matrix and the extrinsic tvec as written (cm):
    the written standing_point_2d is the written cm world point through that projection."""
    root, cams, *_ = annotated_scene
    P = {}
    for v, (name, *_) in enumerate(CAMERAS):
        K, _ = read_intrinsics(root / "calibrations" / "intrinsic_zero" / f"intr_{name}.xml")
        rvec, tvec_cm = read_extrinsics(root / "calibrations" / "extrinsic" / f"extr_{name}.xml", 1.0)
        P[v + 1] = K @ np.column_stack([rodrigues(rvec), tvec_cm])
    n = 0
    for rows in mvchm_read_outside(root).values():
        for cam_id, box, sp, cell, inside, world in rows:
            h = P[cam_id] @ np.r_[world, 1.0]
            np.testing.assert_allclose(h[:2] / h[2], sp, atol=0.02)
            assert box[2] > box[0] and box[3] > box[1]
            n += 1
    assert n > 20


def test_mvbench_reads_the_written_all_json_as_wildtrack_plus(annotated_scene):
    root, _, _, proposals = annotated_scene
    ds = load_dataset(root)
    assert ds.kind == "wildtrack+" and ds.outside_frames == list(FRAMES)
    for f in FRAMES:
        got = np.array(sorted(tuple(o.xy) for o in ds.outside(f)))
        np.testing.assert_allclose(got, np.array(sorted(map(tuple, proposals[f]))), atol=2e-4)


def test_wildtrack_outside_json_in_metres_still_reads_like_all_json_in_cm(annotated_scene, tmp_path):
    """The loader keeps reading mvbench synth's Wildtrack spelling (<frame>_outside.json, metres)."""
    root, *_ = annotated_scene
    other = tmp_path / "wt"
    other.mkdir()
    for name in ("calibrations", "annotations_positions"):
        (other / name).symlink_to(root / name)
    (other / "annotations_positions_outside").mkdir()
    for f in FRAMES:
        data = json.loads((root / "annotations_positions_outside" / f"{f:08d}_all.json").read_text())
        for e in data:
            for o in e["outsiders"]:
                w = o.pop("standing_point_world")
                o["3d"] = [c / 100 for c in w]
        (other / "annotations_positions_outside" / f"{f:08d}_outside.json").write_text(json.dumps(data))
    a, b = load_dataset(root), load_dataset(other)
    assert b.kind == "wildtrack+"
    for f in FRAMES:
        np.testing.assert_allclose(sorted(tuple(o.xy) for o in a.outside(f)), sorted(tuple(o.xy) for o in b.outside(f)),
                                   atol=1e-9)


# ---- the two spellings in one folder -----------------------------------------------------------
def _copy_scene(root: Path, dst: Path) -> Path:
    dst.mkdir()
    for name in ("calibrations", "annotations_positions"):
        (dst / name).symlink_to(root / name)
    return dst


def test_annotator_refuses_to_leave_a_frame_with_both_spellings(annotated_scene, tmp_path):
    root, *_ = annotated_scene
    wt = _copy_scene(root, tmp_path / "wt")
    out = wt / "annotations_positions_outside"
    out.mkdir()
    (out / "00000005_outside.json").write_text("[]")  # mvbench synth's spelling for Wildtrack
    det = root.parent / "dets.csv"
    with pytest.raises(MvbenchError, match="another layout"):
        annotate_outside(wt, det, frames="5")
    assert sorted(p.name for p in out.iterdir()) == ["00000005_outside.json"]


def test_annotator_with_force_replaces_the_other_spelling(annotated_scene, tmp_path):
    root, *_ = annotated_scene
    wt = _copy_scene(root, tmp_path / "wt")
    out = wt / "annotations_positions_outside"
    out.mkdir()
    (out / "00000005_outside.json").write_text("[]")
    annotate_outside(wt, root.parent / "dets.csv", frames="5", force=True)
    assert sorted(p.name for p in out.iterdir()) == ["00000005_all.json", "mvbench_outside_report.json"]
    assert load_dataset(wt).outside(5)


def test_loader_refuses_a_frame_with_two_outside_files(annotated_scene, tmp_path):
    root, *_ = annotated_scene
    wt = _copy_scene(root, tmp_path / "wt")
    (wt / "annotations_positions_outside").mkdir()
    for name in ("00000005_all.json", "00000005_outside.json"):
        (wt / "annotations_positions_outside" / name).write_text("[]")
    with pytest.raises(DataError, match="two outside files for frame 5"):
        load_dataset(wt)


# ---- frames annotated "+" ------------------------------------------------------------------------
@pytest.fixture()
def partial(annotated_scene, tmp_path):
    root, *_ = annotated_scene
    wt = _copy_scene(root, tmp_path / "wt")
    annotate_outside(wt, root.parent / "dets.csv", frames="5")
    return wt


def test_annotating_a_subset_marks_only_those_frames_as_plus(partial):
    ds = load_dataset(partial)
    assert ds.kind == "wildtrack+" and ds.has_outside
    assert ds.outside_frames == [5]
    assert ds.outside(5) and ds.outside(0) is None and ds.outside(10) is None


def test_frame_whose_outside_file_lists_nobody_is_empty_not_none(partial):
    (partial / "annotations_positions_outside" / "00000010_all.json").write_text(
        json.dumps([{"cam_id": v, "outsiders": []} for v in range(1, 8)]))
    ds = load_dataset(partial)
    assert ds.outside_frames == [5, 10]
    assert ds.outside(10) == [] and ds.outside(0) is None


def test_info_says_how_many_frames_are_annotated_plus(partial, capsys):
    main(["info", str(partial)])
    out = capsys.readouterr().out
    assert "kind      wildtrack+ (1 of 3 frames)" in out
    assert "the other 2 frames are not annotated outside" in out


def test_info_json_keeps_its_keys_and_adds_the_outside_frame_counts(partial, capsys):
    main(["info", str(partial), "--json"])
    s = json.loads(capsys.readouterr().out)
    assert list(s) == ["root", "kind", "synthetic", "cameras", "grid", "frames", "people", "outside", "images", "config",
                       "boxes", "warnings"]
    assert s["boxes"]["inside"] == 1.0 and s["warnings"] == []        # the scene's people sit in their boxes
    assert s["outside"]["frames"] == 1 and s["outside"]["of_frames"] == 3 and s["outside"]["complete"] is False
    assert set(s["outside"]) == {"frames", "person_frames", "of_frames", "complete"}


def test_oracle_with_outside_warns_about_frames_without_outside_file(partial, tmp_path):
    from mvbench.views.detection_files import detections_from_annotations
    s = detections_from_annotations(partial, tmp_path / "d.csv", outside=True)
    assert any("2 of the frames have no outside-annotation file" in w for w in s["warnings"]), s["warnings"]


def test_report_file_alone_does_not_make_a_plus_dataset(annotated_scene, tmp_path):
    root, *_ = annotated_scene
    wt = _copy_scene(root, tmp_path / "wt")
    (wt / "annotations_positions_outside").mkdir()
    (wt / "annotations_positions_outside" / "mvbench_outside_report.json").write_text("{}")
    ds = load_dataset(wt)
    assert ds.kind == "wildtrack" and ds.outside_frames == [] and ds.outside(0) is None


# ---- the reader follows MvCHM's Wildtrack loader ------------------------------------------------
def _one_frame_file(partial, outsiders):
    (partial / "annotations_positions_outside" / "00000005_all.json").write_text(
        json.dumps([{"cam_id": 1, "outsiders": outsiders}] + [{"cam_id": v, "outsiders": []} for v in range(2, 8)]))
    return load_dataset(partial).outside(5)


def test_outsider_whose_box_is_all_minus_one_is_skipped(partial):
    rec = {"xmin": 10, "ymin": 20, "xmax": 40, "ymax": 120, "standing_point_2d": [25, 120],
           "standing_point_world": [-500.0, 100.0, 0.0]}
    people = _one_frame_file(partial, [rec, {**rec, "xmin": -1, "ymin": -1, "xmax": -1, "ymax": -1,
                                             "standing_point_world": [1500.0, 100.0, 0.0]}])
    assert len(people) == 1
    np.testing.assert_allclose(people[0].xy, [-5.0, 1.0])


def test_outsider_without_outside_id_reads(partial):
    """MvCHM's Wildtrack schema has no outside_id; mvbench writes one, but a file without it reads."""
    rec = {"xmin": 10, "ymin": 20, "xmax": 40, "ymax": 120, "standing_point_2d": [25, 120],
           "standing_point_world": [-500.0, 100.0, 0.0]}
    (p,) = _one_frame_file(partial, [rec])
    assert p.boxes[0] is not None and p.standing_points[0] == (25.0, 120.0)
