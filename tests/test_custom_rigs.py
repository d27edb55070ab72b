"""The commands on a rig of one's own: a config.json sequence whose grid, origin and camera count are
none of the built-in kinds' (MultiviewX's people re-encoded on a 30 x 20 m grid from (-2, -3) m,
with all six cameras or three of them). Each command must use the sequence's own grid, origin and
cameras: check-calib, mask (every method), annotate-outside, track, the torch adapter."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from conftest import need_data
from gmvdsets import CUSTOM_RIG, RIG_TRAIN, cli, custom_rig, rig_collection
from mvbench.datasets import load_dataset

#: CUSTOM_RIG's area in metres (x0, x1, y0, y1): MultiviewX's own is (0, 25, 0, 16)
AREA = (-2.0, 28.0, -3.0, 17.0)


@pytest.fixture
def rig3(tmp_path):
    """MultiviewX's test data on CUSTOM_RIG, cameras 1, 3 and 5 only."""
    return custom_rig(tmp_path, cameras=[0, 2, 4], dst_name="rig3")


def test_the_custom_rig_holds_the_same_people_in_its_own_grid(tmp_path, rig3):
    ds, plain = load_dataset(rig3), load_dataset(need_data("multiviewx"))
    assert ds.grid.shape == (1200, 800) and ds.grid.origin == (-2.0, -3.0) and ds.grid.extent == AREA
    assert [c.name for c in ds.cameras] == ["Camera1", "Camera3", "Camera5"] and ds.config.num_cam == 3
    f = ds.frames[0]
    assert (ds.annotations(f).pids != plain.annotations(f).pids).all()
    np.testing.assert_allclose(ds.grid.pid_to_xy(ds.annotations(f).pids), plain.grid.pid_to_xy(plain.annotations(f).pids),
                               atol=1e-9)
    np.testing.assert_array_equal(ds.annotations(f).boxes, plain.annotations(f).boxes[:, [0, 2, 4]])


# ---- check-calib ------------------------------------------------------------------------------
def test_check_calib_checks_the_rigs_cameras_over_its_area(rig3):
    code, out, err = cli("check-calib", rig3, "--json", "-")
    assert code == 0, err
    rep = json.loads(out)
    _, plain_out, _ = cli("check-calib", need_data("multiviewx"), "--json", "-")
    plain = {c["name"]: c for c in json.loads(plain_out)["cameras"]}
    assert [c["name"] for c in rep["cameras"]] == ["Camera1", "Camera3", "Camera5"] and len(rep["verdicts"]) == 3
    assert rep["bev_map"]["extent_m"] == list(AREA)
    for c in rep["cameras"]:
        # the same boxes and the same world positions: the same foot-point residuals ...
        assert c["residuals"]["n"] == plain[c["name"]]["residuals"]["n"]
        assert c["residuals"]["distortion"]["median_px"] == pytest.approx(
            plain[c["name"]]["residuals"]["distortion"]["median_px"], abs=1e-6)
        # ... but the coverage is of the rig's larger area
        assert c["sanity"]["coverage"] < plain[c["name"]]["sanity"]["coverage"]
    # the edge profile measures distances to the rig's edge: nobody stands within 1 m of it
    assert rep["edge_profile"][0]["n"] == 0 < json.loads(plain_out)["edge_profile"][0]["n"]


# ---- mask ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["coverage", "margin", "density"])
def test_mask_is_on_the_rigs_grid(rig3, tmp_path, method):
    out = tmp_path / f"{method}.mask.json"
    code, _, err = cli("mask", rig3, "--method", method, "--out", out, "--no-preview", "--json", tmp_path / "r.json")
    assert code == 0, err
    doc = json.loads(out.read_text())
    arr = np.load(tmp_path / f"{method}.npy")
    assert arr.shape == (300, 200) and doc["grid"]["shape"] == [300, 200]          # 10 cm cells over 30 x 20 m
    assert doc["grid"]["origin"] == [-2.0, -3.0] and doc["area_grid"]["shape"] == [1200, 800]
    assert 0 < arr.sum() < arr.size


def test_coverage_mask_counts_the_rigs_own_cameras(tmp_path, rig3):
    six = custom_rig(tmp_path, dst_name="rig6")
    for root, views in ((rig3, 3), (six, 6)):
        code, _, err = cli("mask", root, "--method", "coverage", "--min-views", views, "--out",
                           tmp_path / f"c{views}.mask.json", "--no-preview")
        assert code == 0, err
    code, _, err = cli("mask", rig3, "--method", "coverage", "--min-views", 4, "--dry-run")
    assert code == 2 and "--min-views must be 1..3 for this rig" in err and err.count("\n") == 1
    three, all6 = np.load(tmp_path / "c3.npy"), np.load(tmp_path / "c6.npy")
    assert three.shape == all6.shape == (300, 200) and three.sum() != all6.sum()


def test_mask_import_resamples_onto_the_rigs_grid_and_the_default_name_is_the_rigs(rig3, tmp_path, monkeypatch):
    src = tmp_path / "keep.npy"
    np.save(src, np.ones((250, 160), bool))                         # MultiviewX's own area on 10 cm cells
    monkeypatch.chdir(tmp_path)
    (tmp_path / "annotations").mkdir()
    code, _, err = cli("mask", rig3, "--method", "import", "--import", src, "--import-grid", "0,0,0.1,250,160",
                       "--no-preview")
    assert code == 0, err
    out = tmp_path / "annotations" / "multiviewx-rig3.mask.json"           # never the released set's multiviewx.mask.json
    assert out.is_file() and not (tmp_path / "annotations" / "multiviewx.mask.json").exists()
    arr = np.load(out.with_name("multiviewx-rig3.npy"))
    assert json.loads(out.read_text())["grid"]["origin"] == [0.0, 0.0]       # import alone keeps the array's grid
    code, _, err = cli("mask", rig3, "--method", "import,margin", "--import", src, "--import-grid", "0,0,0.1,250,160",
                       "--margin", "0", "--out", tmp_path / "both.mask.json", "--no-preview")
    assert code == 0, err
    both = np.load(tmp_path / "both.npy")
    assert arr.sum() == 250 * 160 and both.shape == (300, 200) and both.sum() == 250 * 160
    assert both[20:270, 30:190].all() and not both[:20].any()              # MultiviewX's area sits at (+2, +3) m


# ---- annotate-outside ---------------------------------------------------------------------------
def test_annotate_outside_uses_the_rigs_area(tmp_path):
    plus = need_data("multiviewx_plus_demo")
    rig = custom_rig(tmp_path, "multiviewx_plus_demo", dst_name="rigp")       # without its outside files
    dets = tmp_path / "dets.csv"
    code, _, err = cli("detections", "from-annotations", plus, "--outside", "--out", dets)
    assert code == 0, err
    reps = {}
    for name, root in (("plain", plus), ("rig", rig)):
        code, out, err = cli("annotate-outside", root, "--detections", dets, "--out", tmp_path / f"out-{name}", "--json")
        assert code == 0, err
        reps[name] = json.loads(out)
    inside = [q["xy"] for f in reps["rig"]["frames"] for q in f["inside_unannotated"]]
    # the outsider at (-1.3, 2.3) m is outside MultiviewX's area but inside the rig's
    assert len(inside) == 1 and inside[0][0] == pytest.approx(-1.34, abs=0.1) and inside[0][1] == pytest.approx(2.27, abs=0.1)
    assert not any(f["inside_unannotated"] for f in reps["plain"]["frames"])
    assert reps["rig"]["totals"]["outside"] < reps["plain"]["totals"]["outside"]
    (tmp_path / "out-rig" / "mvbench_outside_report.json").unlink()
    (tmp_path / "out-rig").rename(rig / "annotations_positions_outside")
    ds = load_dataset(rig)
    assert ds.kind == "multiviewx+" and ds.outside_frames == [0, 1]
    xy = np.array([p.xy for f in ds.outside_frames for p in ds.outside(f)])
    assert len(xy) == reps["rig"]["totals"]["outside"] and not ds.grid.contains(xy).any()


# ---- track --------------------------------------------------------------------------------------
def test_track_reads_and_writes_the_rigs_cells_at_its_frame_rate(tmp_path):
    from mvbench.evaluation.files.writers import write_detections
    rig = custom_rig(tmp_path, config=dict(CUSTOM_RIG, frame_rate=5))
    plain_root = need_data("multiviewx")
    ds, plain = load_dataset(rig), load_dataset(plain_root)
    assert ds.frame_rate == 5.0 and plain.frame_rate == 2.0
    for d, name in ((ds, "rig"), (plain, "plain")):                      # 'frame gx gy' in each folder's cells
        write_detections(d.ground_truth("all"), tmp_path / f"{name}.txt", format="mvdet", grid=d.grid)
    code, _, err = cli("track", tmp_path / "rig.txt", "--root", rig, "--out", tmp_path / "t.csv")
    assert code == 0 and "5 fps" in err, err                                # config.json's frame_rate
    code, _, err = cli("track", tmp_path / "rig.txt", "--root", rig, "--fps", 2, "--out", tmp_path / "t2.csv")
    assert code == 0, err
    code, _, err = cli("track", tmp_path / "plain.txt", "--root", plain_root, "--out", tmp_path / "p.csv")
    assert code == 0 and "2 fps" in err, err
    # the rig's cells read on the rig's grid: the same tracks, in the same metres, as on MultiviewX
    rig_t, plain_t = pd.read_csv(tmp_path / "t2.csv"), pd.read_csv(tmp_path / "p.csv")
    assert len(plain_t) > 100
    pd.testing.assert_frame_equal(rig_t[["frame", "id"]], plain_t[["frame", "id"]])
    np.testing.assert_allclose(rig_t[["x", "y"]].to_numpy(), plain_t[["x", "y"]].to_numpy(), atol=1e-6)
    code, _, err = cli("track", tmp_path / "rig.txt", "--root", rig, "--out", tmp_path / "t.txt", "--out-format",
                       "earlybird")
    assert code == 0, err
    eb = np.loadtxt(tmp_path / "t.txt", delimiter=",")
    cells = ds.grid.xy_to_cell(pd.read_csv(tmp_path / "t.csv")[["x", "y"]].to_numpy(), rounding=False)
    np.testing.assert_allclose(eb[:, 7:9], cells, atol=1e-3)                # written in the rig's cells
    assert eb[:, 7].min() >= 80 and eb[:, 8].min() >= 120                   # MultiviewX's (0, 0) is cell (80, 120)


def test_a_bad_frame_rate_in_config_json_is_a_one_line_error(tmp_path):
    rig = custom_rig(tmp_path)
    for bad in (0, -2, "10", True):
        (rig / "config.json").write_text(json.dumps(dict(CUSTOM_RIG, frame_rate=bad)))
        code, _, err = cli("info", rig)
        assert code == 2 and err.count("\n") == 1 and str(rig / "config.json") in err and "frame_rate must be" in err


# ---- the torch adapter ----------------------------------------------------------------------------
def test_torch_adapter_serves_the_rigs_cameras_and_grid(tmp_path):
    pytest.importorskip("torch")
    from mvbench.datasets.torch_adapter import torch_dataset
    rig = custom_rig(tmp_path, "multiviewx_demo_v1", cameras=[0, 2, 4], images=True)
    ds, plain = load_dataset(rig), load_dataset(need_data("multiviewx_demo_v1"))
    tds = torch_dataset(ds, split="train", image_scale=0.25)
    item = tds[0]
    assert item["sequence"] is None and item["images"].shape == (3, 3, 270, 480) and len(item["boxes"]) == 3
    assert item["bev"].shape == (300, 200) and tds.bev_grids[None].origin == (-2.0, -3.0)
    a = plain.annotations(item["frame"])
    seen = ~np.isnan(a.boxes[:, [0, 2, 4], 0]).all(axis=1)                  # the people cameras 1, 3, 5 see
    np.testing.assert_allclose(item["positions"].numpy(), plain.grid.pid_to_xy(a.pids[seen]), atol=1e-9)
    cx, cy = tds.bev_grids[None].xy_to_cell(item["positions"].numpy()[0], rounding=False).astype(int)
    assert float(item["bev"][cx, cy]) == pytest.approx(1.0)


def test_torch_adapter_over_a_collection_gives_each_sequence_its_own_grid(tmp_path):
    pytest.importorskip("torch")
    from mvbench.datasets.collection import load_collection
    from mvbench.datasets.torch_adapter import torch_dataset
    tds = torch_dataset(load_collection(rig_collection(tmp_path)), split="train", images=False)
    assert len(tds) == 20 and set(tds.bev_grids) == set(RIG_TRAIN)
    a, b = tds[0], tds[len(tds) - 1]
    assert (a["sequence"], b["sequence"]) == RIG_TRAIN
    assert a["bev"].shape == (300, 200) and b["bev"].shape == (280, 180)
    assert (len(a["boxes"]), len(b["boxes"])) == (6, 3)


def test_eval_refuses_the_released_default_mask_on_a_grid_of_its_own(tmp_path):
    from gmvdsets import MULTIVIEWX_CONFIG, cli, copy_set
    rig = custom_rig(tmp_path, dst_name="rigm")
    pred = tmp_path / "p.csv"
    pred.write_text("frame,x,y\n1,1.0,1.0\n")
    code, _, se = cli("eval", pred, "--root", rig, "--mask", "--bootstrap", 0)
    assert code == 2 and "grid of its own" in se
    same = copy_set(tmp_path, "multiviewx", MULTIVIEWX_CONFIG, "mvx_gmvd")   # GMVD's config: the released grid
    code, _, se = cli("eval", pred, "--root", same, "--mask", "--bootstrap", 0)
    assert "grid of its own" not in se
