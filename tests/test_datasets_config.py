"""A folder's config.json (GMVD's rig file) gives its grid, cameras and frames: GMVD's own files for
Wildtrack and MultiviewX change no number, a GMVD-like 800 x 1200 sequence reads as GMVD reads it,
and every contradiction with the folder is a one-line error naming config.json."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import need_data
from gmvdsets import MULTIVIEWX_CONFIG, WILDTRACK_CONFIG, cli, copy_set
from mvbench.datasets import load_dataset
from mvbench.datasets.config import read_config
from mvbench.errors import DataError


def eval_moda(pred, root, *extra):
    code, out, err = cli("eval", pred, "--root", root, "--bootstrap", "0", "--json", "-", "-q", *extra)
    assert code == 0, err
    return json.loads(out)["methods"][0]["metrics"]


def assert_same_dataset(a, b):
    assert a.grid == b.grid and a.frames == b.frames and a.split("test") == b.split("test")
    pd.testing.assert_frame_equal(a.ground_truth("all"), b.ground_truth("all"))
    for ca, cb in zip(a.cameras, b.cameras, strict=True):
        assert ca.name == cb.name and ca.image_size == cb.image_size and ca.depth_sign == cb.depth_sign
        assert np.array_equal(ca.K, cb.K) and np.array_equal(ca.R, cb.R) and np.array_equal(ca.t, cb.t)
    sa, sb = a.summary(), b.summary()
    for s in (sa, sb):
        s.pop("root"), s.pop("config")
    assert sa == sb


# ---- GMVD's configs of the classic sets change nothing -------------------------------------
@pytest.mark.parametrize("name,config,unit,shape", [("wildtrack", WILDTRACK_CONFIG, "cm", (480, 1440)),
                                                    ("multiviewx", MULTIVIEWX_CONFIG, "m", (1000, 640))])
def test_gmvds_config_of_a_classic_set_changes_no_number(tmp_path, name, config, unit, shape):
    plain = load_dataset(copy_set(tmp_path, name, dst_name="plain"))
    ds = load_dataset(copy_set(tmp_path, name, config))
    assert ds.config is not None and plain.config is None
    assert ds.config.unit == unit and ds.grid.shape == shape and ds.grid is plain.grid
    assert_same_dataset(ds, plain)


def test_mvbench_info_with_gmvds_wildtrack_config_prints_the_same_numbers_and_the_unit_rule(tmp_path):
    plain = copy_set(tmp_path, "wildtrack", dst_name="plain")
    root = copy_set(tmp_path, "wildtrack", WILDTRACK_CONFIG)
    (c0, out0, _), (c1, out1, _) = cli("info", plain), cli("info", root)
    assert c0 == c1 == 0
    cfg_lines = [ln for ln in out1.splitlines() if ln.startswith("config ") or ln.startswith("          unit")]
    assert len(cfg_lines) == 2
    assert "grid_shape [480, 1440] read as 480 x 1440 (x = pos % R = pos % 480" in cfg_lines[0]
    assert "num_cam 7; num_frames 2000; images 1920x1080" in cfg_lines[0]
    assert "unit cm: grid_cell 2.5 is a plausible cell only in centimetres; region_size [12, 36] m agrees" in cfg_lines[1]
    strip = [ln for ln in out1.splitlines() if ln not in cfg_lines and not ln.startswith("dataset ")]
    assert strip == [ln for ln in out0.splitlines() if not ln.startswith("dataset ")]
    code, js, _ = cli("info", root, "--json")
    s = json.loads(js)["config"]
    assert s["unit"] == "cm" and s["grid_shape"] == [480, 1440] and s["num_cam"] == 7
    assert s["image_size"] == [1920, 1080] and s["path"].endswith("config.json") and "centimetres" in s["unit_rule"]


def test_an_eval_scores_the_same_moda_with_gmvds_wildtrack_config(tmp_path):
    pred = need_data("predictions", "mvdet_wildtrack", "test-demo.txt")
    plain = eval_moda(pred, copy_set(tmp_path, "wildtrack", dst_name="plain"))
    with_config = eval_moda(pred, copy_set(tmp_path, "wildtrack", WILDTRACK_CONFIG))
    assert with_config == plain and 80 < plain["MODA"] < 100


# ---- a GMVD-like sequence on its own grid --------------------------------------------------
def gmvd_like(tmp_path):
    """The MultiviewX test set as a GMVD sequence with an 800 x 1200 grid of 2.5 cm: positionIDs
    re-encoded as GMVD reads them (x = pos % C with [R, C] = grid_shape), calibrations kept."""
    root = copy_set(tmp_path, "multiviewx", {"Dataset": "scene", "num_cam": 6, "num_frames": 400,
                                             "img_shape": [1080, 1920], "grid_shape": [800, 1200],
                                             "grid_cell": 0.025, "origin": [0, 0], "region_size": [20, 30]},
                    dst_name="seq1")
    for p in sorted((root / "annotations_positions").glob("*.json")):
        recs = json.loads(p.read_text())
        for r in recs:
            gx, gy = r["positionID"] % 1000, r["positionID"] // 1000      # MultiviewX's own grid
            r["positionID"] = gx + 1200 * gy
        p.write_text(json.dumps(recs))
    return root


def test_a_gmvd_like_sequence_reads_its_positions_on_its_own_grid(tmp_path):
    ds = load_dataset(gmvd_like(tmp_path))
    original = load_dataset(need_data("multiviewx"))
    assert ds.grid.shape == (1200, 800) and ds.grid.cell == 0.025 and ds.grid.origin == (0.0, 0.0)
    assert ds.config.unit == "m" and ds.kind == "multiviewx"
    pids = np.concatenate([ds.annotations(f).pids for f in ds.frames])
    assert (pids != np.concatenate([original.annotations(f).pids for f in original.frames])).any()
    pd.testing.assert_frame_equal(ds.ground_truth("all"), original.ground_truth("all"))


def test_eval_of_a_prediction_in_metres_scores_moda_100_on_the_gmvd_like_sequence(tmp_path):
    root = gmvd_like(tmp_path)
    gt = load_dataset(need_data("multiviewx")).ground_truth("all")
    pred = tmp_path / "pred.csv"
    gt[["frame", "x", "y"]].to_csv(pred, index=False)
    m = eval_moda(pred, root, "--split", "all")
    assert m["MODA"] == 100.0 and m["precision"] == 100.0 and m["recall"] == 100.0


# ---- the unit rule -------------------------------------------------------------------------
def test_a_wildtrack_family_grid_written_in_metres_is_read_in_metres(tmp_path):
    cfg = dict(WILDTRACK_CONFIG, grid_cell=0.025, origin=[-3, -9])
    ds = load_dataset(copy_set(tmp_path, "wildtrack", cfg))
    assert ds.config.unit == "m" and "only in metres" in ds.config.unit_rule
    assert ds.grid == load_dataset(need_data("wildtrack")).grid


@pytest.mark.parametrize("name,unit", [("wildtrack", "cm"), ("multiviewx", "m")])
def test_a_cell_plausible_in_both_units_takes_the_layout_familys_unit(tmp_path, name, unit):
    root = copy_set(tmp_path, name, {"grid_shape": [64, 100], "grid_cell": 0.25, "origin": [0, 0]})
    cfg = read_config(root, name)
    assert cfg.unit == unit and "convention decides" in cfg.unit_rule


def test_a_written_unit_is_used_and_checked(tmp_path):
    ds = load_dataset(copy_set(tmp_path, "multiviewx", dict(MULTIVIEWX_CONFIG, unit="metres")))
    assert ds.config.unit == "m" and ds.config.unit_rule.startswith('written "unit": "metres"')


# ---- refused: one line naming config.json --------------------------------------------------
BAD_MULTIVIEWX = [
    ("num_cam", dict(MULTIVIEWX_CONFIG, num_cam=7), "num_cam 7 but calibrations/extrinsic has 6 cameras"),
    ("grid too small", {**MULTIVIEWX_CONFIG, "grid_shape": [300, 1000], "region_size": [7.5, 25]},
     "grid_shape [300, 1000] has 300000 cells, but"),
    ("unknown unit", dict(MULTIVIEWX_CONFIG, unit="furlong"), "unknown unit 'furlong'"),
    ("written unit contradicts region_size", dict(MULTIVIEWX_CONFIG, unit="cm"), "contradictory unit: region_size [16, 25] m"),
    ("region_size contradicts the cell", dict(MULTIVIEWX_CONFIG, region_size=[1.6, 2.5]), "contradictory unit"),
    ("unit absurd for the cameras", {k: v for k, v in dict(MULTIVIEWX_CONFIG, unit="cm").items() if k != "region_size"},
     "does not fit the cameras"),
    ("cell neither m nor cm", dict(MULTIVIEWX_CONFIG, grid_cell=500, region_size=None), "plausible cell (1 mm .. 1 m) in neither"),
    ("NaN cell", json.dumps(MULTIVIEWX_CONFIG).replace('"grid_cell": 0.025', '"grid_cell": NaN'),
     "grid_cell must be a finite positive number"),
    ("zero cell", dict(MULTIVIEWX_CONFIG, grid_cell=0), "grid_cell must be a finite positive number, got 0"),
    ("negative cell", dict(MULTIVIEWX_CONFIG, grid_cell=-0.025), "grid_cell must be a finite positive number"),
    ("string cell", dict(MULTIVIEWX_CONFIG, grid_cell="0.025"), "grid_cell must be a finite positive number"),
    ("grid_shape a string", dict(MULTIVIEWX_CONFIG, grid_shape="640x1000"), "grid_shape must be a list of two positive integers"),
    ("grid_shape a number", dict(MULTIVIEWX_CONFIG, grid_shape=640000), "grid_shape must be a list of two positive integers"),
    ("grid_shape fractional", dict(MULTIVIEWX_CONFIG, grid_shape=[640.5, 1000]), "grid_shape must be a list"),
    ("grid_shape zero", dict(MULTIVIEWX_CONFIG, grid_shape=[0, 1000]), "grid_shape must be a list"),
    ("no grid_cell", {k: v for k, v in MULTIVIEWX_CONFIG.items() if k != "grid_cell"}, "no 'grid_cell'"),
    ("origin not numbers", dict(MULTIVIEWX_CONFIG, origin=["0", 0]), "origin must be a list of two finite numbers"),
    ("num_frames too few", dict(MULTIVIEWX_CONFIG, num_frames=5), "num_frames 5 (frames 0..4), but 00010.json"),
    ("img_shape not a list", dict(MULTIVIEWX_CONFIG, img_shape=1080), "img_shape must be a list"),
    ("invalid JSON", '{"grid_shape": [640, 1000], "grid_cell": ', "malformed JSON"),
    ("not an object", "[640, 1000]", "expected a JSON object"),
]


@pytest.mark.parametrize("case,config,needle", BAD_MULTIVIEWX, ids=[c[0] for c in BAD_MULTIVIEWX])
def test_a_bad_config_json_is_a_one_line_error_naming_it(tmp_path, case, config, needle):
    if isinstance(config, dict):
        config = json.dumps({k: v for k, v in config.items() if v is not None})
    root = copy_set(tmp_path, "multiviewx", config)
    with pytest.raises(DataError) as e:
        load_dataset(root)
    assert str(root / "config.json") in str(e.value) and needle in str(e.value), str(e.value)
    code, _, err = cli("info", root)
    assert code == 2 and err.count("\n") == 1 and "config.json" in err and needle in err, err


def test_a_wildtrack_config_in_metres_is_refused_by_the_cli_in_one_line(tmp_path):
    root = copy_set(tmp_path, "wildtrack", dict(WILDTRACK_CONFIG, unit="m"))
    res = subprocess.run([sys.executable, "-m", "mvbench", "info", str(root)], capture_output=True, text=True)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    assert str(root / "config.json") in res.stderr and "contradictory unit" in res.stderr


def test_img_shape_contradicting_the_images_is_refused(tmp_path):
    src = need_data("multiviewx_demo_v1")
    root = copy_set(tmp_path, "multiviewx_demo_v1", dict(MULTIVIEWX_CONFIG, img_shape=[720, 1280]))
    for v in range(1, 7):
        (root / "Image_subsets" / f"C{v}").mkdir(parents=True)
        shutil.copy(src / "Image_subsets" / f"C{v}" / "0000.jpg", root / "Image_subsets" / f"C{v}")
    with pytest.raises(DataError, match=r"config.json: img_shape \[720, 1280\] \(H, W\) but camera Camera1's images"):
        load_dataset(root)
    (root / "config.json").write_text(json.dumps(MULTIVIEWX_CONFIG))
    assert load_dataset(root).cameras[0].image_size == (1920, 1080)


def test_info_warns_when_the_grid_does_not_sit_where_the_cameras_see_the_people(tmp_path):
    """A cm cell with a metre origin passes every check of the file (the unit rule says cm, the
    region agrees, the cameras' distance is plausible) but shifts the grid by the origin: `info`
    projects the annotated people into their boxes and warns; the right origin, the real data
    and a custom rig put every one in its box."""
    from gmvdsets import custom_rig
    mixed = copy_set(tmp_path, "wildtrack", dict(WILDTRACK_CONFIG, origin=[-3, -9]), "mixed")
    code, out, err = cli("info", mixed)
    assert code == 0 and err.count("\n") == 1 and "mvbench: warning:" in err and "config.json" in err
    assert "project into their boxes" in err and "origin, grid_cell and the unit" in err
    line = next(ln for ln in out.splitlines() if ln.startswith("boxes"))
    assert float(line.split()[1]) < 10
    for root in (copy_set(tmp_path, "wildtrack", WILDTRACK_CONFIG, "right"), need_data("wildtrack"),
                 custom_rig(tmp_path)):
        code, out, err = cli("info", root, "--json")
        s = json.loads(out)
        assert code == 0 and err == "" and s["warnings"] == [] and s["boxes"]["inside"] == 1.0, root
        assert s["boxes"]["sampled"] > 100 and s["boxes"]["frames"] == 5
