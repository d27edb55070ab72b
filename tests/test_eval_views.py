"""`mvbench eval --cameras LIST --gt-visible-in K` (people seen by too few of the cameras are
ignored, not missed) and `--by-views` (recall by how many cameras see each person, precision by
how many cover each prediction), checked against counts made directly from the annotation files
and the calibration."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from conftest import need_data
from gmvdsets import cli
from mvbench.datasets import load_dataset
from mvbench.datasets.cameras import parse_camera_list
from mvbench.evaluation.scoring import evaluate
from mvbench.errors import UsageError

CAMS = "1,3,5,7"


@pytest.fixture(scope="module")
def wild():
    return need_data("wildtrack")


@pytest.fixture(scope="module")
def pred(wild):
    return need_data("predictions") / "mvdet_wildtrack" / "test-demo.txt"


def listed_views(root, frames, cams):
    """Per annotated person (in file order, visible in some view): how many of ``cams`` (0-based)
    have a box, read straight from the JSON files."""
    rows = []
    for f in frames:
        for rec in json.loads((root / "annotations_positions" / f"{f:08d}.json").read_text()):
            boxes = [v for v in rec["views"] if v["xmin"] != -1 or v["xmax"] != -1]
            if boxes:
                rows.append((f, sum(1 for v in boxes if v["viewNum"] in cams)))
    return pd.DataFrame(rows, columns=["frame", "views"])


def run_json(tmp_path, *args):
    out = tmp_path / "r.json"
    code, _, se = cli("eval", *args, "--json", out, "--force")
    assert code == 0, se
    return json.loads(out.read_text())


# ---- the ignore rule -------------------------------------------------------------------------
def test_a_prediction_matched_to_an_ignored_person_counts_neither_way():
    gt = pd.DataFrame({"frame": [0, 0, 0], "x": [0.0, 5.0, 10.0], "y": [0.0, 0.0, 0.0]})
    pr = pd.DataFrame({"frame": [0, 0, 0], "x": [0.1, 5.1, 20.0], "y": [0.0, 0.0, 0.0]})
    ign = np.array([False, True, True])          # the person at 5 m matched, the one at 10 m not
    r = evaluate(gt, pr, 0.5, frames=[0], gt_ignore=ign)
    assert r.counts == {"TP": 1, "FP": 1, "FN": 0, "N_gt": 1, "N_pred": 2}
    assert int(r.frame_counts["ignored"].sum()) == 1
    plain = evaluate(gt, pr, 0.5, frames=[0])
    assert plain.counts == {"TP": 2, "FP": 1, "FN": 1, "N_gt": 3, "N_pred": 3}
    assert r.metrics["MODA"] == 0.0 and plain.metrics["MODA"] == pytest.approx(100 / 3)


def test_matching_is_done_against_every_person_as_usual():
    # the prediction is nearer the ignored person: it is matched there, and the counted one is missed
    gt = pd.DataFrame({"frame": [0, 0], "x": [0.0, 0.6], "y": [0.0, 0.0]})
    pr = pd.DataFrame({"frame": [0], "x": [0.45], "y": [0.0]})
    r = evaluate(gt, pr, 0.5, frames=[0], gt_ignore=np.array([False, True]))
    assert r.counts == {"TP": 0, "FP": 0, "FN": 1, "N_gt": 1, "N_pred": 0}
    with pytest.raises(UsageError, match="only defined for --compat strict"):
        evaluate(gt, pr, 0.5, compat="pyeval", gt_ignore=np.array([False, True]))


@pytest.mark.parametrize("k", [1, 2, 3])
def test_gt_visible_in_keeps_exactly_the_people_seen_by_k_listed_cameras(wild, pred, tmp_path, k):
    ds = load_dataset(wild)
    v = listed_views(wild, ds.split("test"), {0, 2, 4, 6})
    doc = run_json(tmp_path, pred, "--root", wild, "--cameras", CAMS, "--gt-visible-in", k, "--bootstrap", 0)
    m = doc["methods"][0]
    assert m["counts"]["N_gt"] == int((v["views"] >= k).sum())
    assert doc["gt"]["n_ignored"] == int((v["views"] < k).sum())
    assert doc["gt"]["n_ignored"] > 0 or k == 1          # nobody of this split is seen only by cameras 2, 4, 6
    assert doc["settings"]["cameras"] == CAMS and doc["settings"]["gt_visible_in"] == k
    assert "at least" in doc["gt"]["rule"]


def test_one_camera_of_all_is_the_fields_convention(wild, pred, tmp_path):
    a = run_json(tmp_path, pred, "--root", wild, "--gt-visible-in", 1, "--bootstrap", 0)["methods"][0]
    b = run_json(tmp_path, pred, "--root", wild, "--bootstrap", 0)
    assert a["counts"] == b["methods"][0]["counts"] and a["metrics"] == b["methods"][0]["metrics"]
    assert not {"cameras", "gt_visible_in", "by_views"} & set(b["settings"])      # the default JSON is as before


# ---- by views ---------------------------------------------------------------------------------
def test_recall_by_views_counts_the_annotations_and_the_matches(wild, pred, tmp_path):
    ds = load_dataset(wild)
    frames = ds.split("test")
    v = listed_views(wild, frames, {0, 2, 4, 6})
    doc = run_json(tmp_path, pred, "--root", wild, "--cameras", CAMS, "--by-views", "--bootstrap", 100)
    m = doc["methods"][0]
    bv = m["by_views"]
    assert [e["views"] for e in bv] == list(range(5))
    for e in bv:
        assert e["n_gt"] == int((v["views"] == e["views"]).sum()), e
        if e["n_gt"]:
            assert e["recall_ci"][0] <= e["recall"] <= e["recall_ci"][1]
    assert sum(e["tp"] for e in bv) == m["counts"]["TP"] and sum(e["n_gt"] for e in bv) == m["counts"]["N_gt"]
    # the matched people, bucket by bucket, from evaluate's own matches
    gt = ds.ground_truth("test")
    r = evaluate(gt, pd.read_csv(pred, sep=r"\s+", header=None, names=["frame", "gx", "gy"]).pipe(
        lambda t: pd.DataFrame({"frame": t.frame, "x": -3 + 0.025 * t.gx, "y": -9 + 0.025 * t.gy})), 0.5, frames=frames)
    matched = np.zeros(len(gt), bool)
    matched[r.match_arrays["gt"]] = True
    views = ds.view_counts("test", (0, 2, 4, 6))
    np.testing.assert_array_equal(views, v["views"].to_numpy())
    for e in bv:
        assert e["tp"] == int(matched[views == e["views"]].sum())
    # precision side: every prediction in a bucket, the buckets from the calibration
    assert sum(e["n_pred"] for e in bv) == m["counts"]["N_pred"]
    assert sum(e["pred_tp"] for e in bv) == m["counts"]["TP"]


def test_precision_by_coverage_uses_the_listed_cameras_projection(wild, pred, tmp_path):
    from mvbench.views.visibility import ground_points, views_seeing
    ds = load_dataset(wild)
    t = pd.read_csv(pred, sep=r"\s+", header=None, names=["frame", "gx", "gy"])
    xy = np.column_stack([-3 + 0.025 * t.gx, -9 + 0.025 * t.gy])
    cover = views_seeing([ds.cameras[i] for i in (0, 2, 4, 6)], ground_points(xy))
    bv = run_json(tmp_path, pred, "--root", wild, "--cameras", CAMS, "--by-views", "--bootstrap", 0)["methods"][0]["by_views"]
    assert [e["n_pred"] for e in bv] == [int((cover == k).sum()) for k in range(5)]


def test_by_views_in_the_terminal_and_a_plot(wild, pred, tmp_path):
    args = ("eval", pred, "--root", wild, "--cameras", "CVLab1,CVLab3,IDIAP1,IDIAP3", "--by-views",
            "--gt-visible-in", 2, "--bootstrap", 0)
    code, so, se = cli(*args)
    assert code == 0, se
    assert "by views" in so and "cameras CVLab1, CVLab3, IDIAP1, IDIAP3" in so and "*" in so
    pytest.importorskip("matplotlib")        # the images extra (the minimum-versions CI job has none)
    png = tmp_path / "v.png"
    code, _, se = cli(*args, "--plot-views", png)
    assert code == 0, se
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ---- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize("spec,message", [("0,1", "camera 0 is out of range"), ("1,8", "camera 8 is out of range"),
                                          ("1,1", "given twice"), ("", "empty camera"), ("1,,2", "empty camera"),
                                          ("CVLab9", "no camera named 'CVLab9'")])
def test_bad_camera_lists(spec, message):
    with pytest.raises(UsageError, match=message):
        parse_camera_list(spec, [f"CVLab{i}" for i in range(1, 5)] + ["IDIAP1", "IDIAP2", "IDIAP3"])


@pytest.mark.parametrize("args,message", [
    (["--cameras", "1,2", "--gt-visible-in", 3], "more than the 2 cameras listed"),
    (["--cameras", "1,9", "--by-views"], "camera 9 is out of range"),
    (["--gt-visible-in", 2, "--compat", "pyeval"], "not defined for --compat pyeval"),
    (["--gt-visible-in", 0], ">= 1"),
    (["--cameras", "1,2"], "needs --gt-visible-in K or --by-views"),
    (["--plot-views", "PNG"], "--plot-views draws --by-views"),
])
def test_bad_options_are_one_line_errors(wild, pred, tmp_path, args, message):
    args = [tmp_path / "v.png" if a == "PNG" else a for a in args]
    code, _, se = cli("eval", pred, "--root", wild, "--bootstrap", 0, *args)
    assert code == 2 and message in se, se
    assert len(se.strip().splitlines()) == 1


def test_by_views_needs_the_per_view_boxes_of_a_dataset(pred, tmp_path):
    gt = need_data("predictions") / "mvdet_wildtrack" / "gt-demo.txt"
    code, _, se = cli("eval", pred, "--gt", gt, "--dataset", "wildtrack", "--by-views")
    assert code == 2 and "per-view boxes" in se


def test_the_bucket_intervals_share_the_runs_resamples(wild, pred, tmp_path):
    a = run_json(tmp_path, pred, "--root", wild, "--bootstrap", 300, "--seed", 4)["methods"][0]
    b = run_json(tmp_path, pred, "--root", wild, "--bootstrap", 300, "--seed", 4, "--by-views")["methods"][0]
    assert a["ci"] == b["ci"]                    # the extra columns change none of the draws
    assert all(e["recall_ci"][0] <= e["recall"] <= e["recall_ci"][1] for e in b["by_views"] if e["n_gt"])
