"""Scores of every real prediction file, against numbers published in SOURCES.md and the logs.

SOURCES.md lists, per file, MODA/MODP/precision/recall from its author's own Hungarian
evaluator (0.5 m) on the predicted frames; the two pedtr files' numbers equal their training
logs, which MVDeTr's copy of MVDet's pyeval produced.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import mvbench
from mvbench.evaluation.files.readers import read_detections
from mvbench.grid import MULTIVIEWX_GRID, WILDTRACK_GRID

from conftest import need_data

WT_TEST = list(range(1800, 2000, 5))
MVX_TEST = list(range(360, 400))


def _p(*parts):
    return need_data("predictions", *parts)


@pytest.fixture(scope="module")
def wt_gt():
    return read_detections(_p("mvdet_wildtrack", "gt-demo.txt"), grid=WILDTRACK_GRID)


@pytest.fixture(scope="module")
def demo():
    return read_detections(_p("mvdet_wildtrack", "test-demo.txt"), grid=WILDTRACK_GRID)


def _rounded(res):
    return tuple(round(res.metrics[k], 1) for k in ("MODA", "MODP", "precision", "recall"))


# ---- logged numbers ----------------------------------------------------------------------
@pytest.mark.parametrize("name,logged", [
    ("run_2023-07-11_07-23-20_best_model.txt", (40.7, 66.9, 72.6, 65.3)),
    ("run_2023-07-12_08-09-45_best_model.txt", (50.8, 68.5, 81.9, 65.3)),
])
def test_pedtr_pyeval_reproduces_logged_numbers(wt_gt, name, logged):
    pred = read_detections(_p("pedtr_mvdetr_fork_wildtrack", name), "pedtr", WILDTRACK_GRID)
    res = mvbench.evaluate(wt_gt, pred, compat="pyeval", grid=WILDTRACK_GRID)
    assert _rounded(res) == logged
    # strict scores all 40 test frames; the 30 frames without predictions are missed
    strict = mvbench.evaluate(wt_gt, pred, frames=WT_TEST)
    assert strict.counts["N_gt"] == 952 and strict.counts["TP"] == res.counts["TP"]
    assert strict.metrics["MODA"] < res.metrics["MODA"] - 20


# ---- every real prediction file ----------------------------------------------------------
WT_FILES = [
    ("mvdet_wildtrack/test-demo.txt", "mvdet", (88.4, 75.6, 93.6, 95.0)),
    ("mvchm_wildtrack/all_res.txt", "mvchm", (81.1, 77.0, 91.1, 89.9)),
    ("mvrpn_wildtrack/all_res_2f7c3a59.txt", "mvrpn", (82.5, 75.8, 90.5, 92.1)),
    ("mvrpn_wildtrack/all_res_4c720dd0.txt", "mvrpn", (73.3, 75.2, 97.3, 75.4)),
    ("mvrpn_wildtrack/all_res_8bd8242f.txt", "mvrpn", (82.5, 76.3, 95.0, 87.1)),
    ("mvrpn_wildtrack/all_res_c4f122cd.txt", "mvrpn", (82.5, 76.3, 95.0, 87.1)),
    ("mvrpn_wildtrack/all_res_a3cbab10.txt", "mvrpn", (75.3, 69.1, 89.4, 85.4)),
    ("mvrpn_wildtrack/all_res_ca5c015b.txt", "mvrpn", (79.4, 76.4, 86.7, 93.8)),
    ("mvrpn_wildtrack/all_res_f6feb45e.txt", "mvrpn", (83.0, 75.5, 90.5, 92.8)),
]


@pytest.mark.parametrize("rel,fmt,published", WT_FILES, ids=[w[0] for w in WT_FILES])
@pytest.mark.parametrize("compat", ["strict", "pyeval", "matlab"])
def test_wildtrack_file_scores_as_published(wt_gt, rel, fmt, published, compat):
    pred = read_detections(_p(*rel.split("/")), fmt, WILDTRACK_GRID)
    frames = WT_TEST if compat == "strict" else None
    res = mvbench.evaluate(wt_gt, pred, compat=compat, frames=frames, grid=WILDTRACK_GRID)
    c = res.counts
    if compat != "strict" and rel.endswith("a3cbab10.txt"):
        # the one real file where the references differ from strict (and from each other)
        strict = mvbench.evaluate(wt_gt, pred, frames=WT_TEST)
        at_radius = strict.matches[np.isclose(strict.matches["distance"], 0.5, atol=1e-9)]
        assert len(at_radius) == 1
        if compat == "pyeval":     # a pair at exactly 0.5 m is not a match for pyeval
            lost = strict.per_frame.set_index("frame")["tp"] - res.per_frame.set_index("frame")["tp"]
            assert lost[lost != 0].to_dict() == {int(at_radius["frame"].iloc[0]): 1}
        else:                      # Hungarian.m's padding returns one match fewer in one frame
            assert c["TP"] == strict.counts["TP"] - 1 and any("Munkres" in n for n in res.notes)
        assert res.metrics["MODA"] == pytest.approx(strict.metrics["MODA"] - 200 / 952, abs=1e-9)
        return
    assert _rounded(res) == published
    assert c["TP"] + c["FN"] == c["N_gt"] == 952 and c["TP"] + c["FP"] == c["N_pred"] == len(pred)


def test_mvrpn_files_score_the_same_against_their_own_gtall(wt_gt):
    own = read_detections(_p("mvrpn_wildtrack", "gtall.txt"), "mvrpn-gt", WILDTRACK_GRID, split_frames=WT_TEST)
    for rel, fmt, published in WT_FILES[2:]:
        pred = read_detections(_p(*rel.split("/")), fmt, WILDTRACK_GRID)
        assert _rounded(mvbench.evaluate(own, pred, frames=WT_TEST)) == published


def test_mvaug_scores_as_published_against_its_own_gt():
    kw = dict(grid=WILDTRACK_GRID, split_frames=WT_TEST)
    gt = read_detections(_p("mvaug_wildtrack", "model_736_epoch_6_pred_0_gt.txt"), "mvaug", **kw)
    pred = read_detections(_p("mvaug_wildtrack", "model_736_epoch_6_pred_0.txt"), "mvaug", **kw)
    assert _rounded(mvbench.evaluate(gt, pred, frames=WT_TEST)) == (93.2, 78.5, 95.4, 97.9)


def test_mvaug_against_wildtrack_annotations(wt_gt):
    pred = read_detections(_p("mvaug_wildtrack", "model_736_epoch_6_pred_0.txt"), "mvaug", WILDTRACK_GRID,
                           split_frames=WT_TEST)
    res = mvbench.evaluate(wt_gt, pred, frames=WT_TEST)
    # its own GT is projected box bottoms; against the positionID GT MODA holds and MODP drops
    assert 90 < res.metrics["MODA"] < 95 and res.metrics["MODP"] < 78.5


@pytest.mark.parametrize("compat", ["strict", "pyeval", "matlab"])
def test_multiviewx_early_model_scores_as_published(compat):
    gt = read_detections(_p("mvdet_multiviewx_early", "gt.txt"), grid=MULTIVIEWX_GRID)
    pred = read_detections(_p("mvdet_multiviewx_early", "test.txt"), grid=MULTIVIEWX_GRID)
    res = mvbench.evaluate(gt, pred, compat=compat, frames=MVX_TEST if compat == "strict" else None,
                           grid=MULTIVIEWX_GRID)
    if compat == "matlab":
        # Hungarian.m's order-dependent padding returns one match fewer than the maximum in one
        # frame (checked against a brute-force model of Hungarian.m in test_eval_parity.py)
        strict = mvbench.evaluate(gt, pred, frames=MVX_TEST)
        assert res.counts["TP"] == strict.counts["TP"] - 1 and any("Munkres" in n for n in res.notes)
        return
    assert _rounded(res) == (27.9, 75.1, 96.6, 28.9)


def test_wildtrack_annotations_equal_mvdet_gt_for_scoring(wildtrack_root, demo, wt_gt):
    ds = mvbench.load_dataset(wildtrack_root)
    a = mvbench.evaluate(ds.ground_truth("test"), demo, frames=ds.split("test"))
    b = mvbench.evaluate(wt_gt, demo, frames=WT_TEST)
    assert a.counts == b.counts and a.metrics == pytest.approx(b.metrics, abs=1e-9)


# ---- the demo file in the three modes -----------------------------------------------------
def test_demo_identical_in_all_modes(wt_gt, demo):
    res = {c: mvbench.evaluate(wt_gt, demo, compat=c, frames=WT_TEST if c == "strict" else None,
                               grid=WILDTRACK_GRID) for c in ("strict", "pyeval", "matlab")}
    for c in ("strict", "matlab"):
        assert res[c].counts == res["pyeval"].counts
        for k, v in res["pyeval"].metrics.items():
            assert res[c].metrics[k] == pytest.approx(v, abs=1e-9)


def test_demo_missing_frames_differ_between_modes(wt_gt, demo):
    half = demo[demo["frame"] < 1900]
    s = mvbench.evaluate(wt_gt, half, frames=WT_TEST)
    p = mvbench.evaluate(wt_gt, half, compat="pyeval", grid=WILDTRACK_GRID)
    m = mvbench.evaluate(wt_gt, half, compat="matlab", grid=WILDTRACK_GRID)
    n_late = int((wt_gt["frame"] >= 1900).sum())
    assert p.counts == m.counts
    assert s.counts["N_gt"] == p.counts["N_gt"] + n_late and s.counts["FN"] == p.counts["FN"] + n_late


def test_demo_trailing_fp_frame_differs_between_modes(wt_gt, demo):
    extra = pd.DataFrame({"frame": [2000, 2000, 2000], "x": [0.0, 1.0, 2.0], "y": [0.0, 0.0, 0.0]})
    pred = pd.concat([demo, extra], ignore_index=True)
    base = mvbench.evaluate(wt_gt, demo, compat="pyeval", grid=WILDTRACK_GRID)
    p = mvbench.evaluate(wt_gt, pred, compat="pyeval", grid=WILDTRACK_GRID)
    m = mvbench.evaluate(wt_gt, pred, compat="matlab", grid=WILDTRACK_GRID)
    assert p.counts["FP"] == base.counts["FP"] and any("after the last" in n for n in p.notes)
    assert m.counts["FP"] == base.counts["FP"] + 3
    with pytest.raises(mvbench.UsageError, match="outside the scored frames: 2000"):
        mvbench.evaluate(wt_gt, pred, frames=WT_TEST)
    s = mvbench.evaluate(wt_gt, pred, frames=WT_TEST, extra_frames="drop")
    assert s.counts["FP"] == base.counts["FP"] and any("dropped" in n for n in s.notes)


def test_mvchm_border_mask_pred_only_raises_precision(wt_gt):
    from mvbench.masks.maskfile import load_mask
    mask = load_mask(need_data("wildtrack", "masks", "n_mask.npy"), grid="mvchm-wildtrack")
    pred = read_detections(_p("mvchm_wildtrack", "all_res.txt"), "mvchm", WILDTRACK_GRID)
    plain = mvbench.evaluate(wt_gt, pred, compat="matlab", grid=WILDTRACK_GRID)
    masked = mvbench.evaluate(wt_gt, pred, compat="matlab", mask=mask, mask_mode="pred-only", grid=WILDTRACK_GRID)
    inside = mask.contains(pred[["x", "y"]].to_numpy())
    assert masked.counts["N_pred"] == inside.sum() < len(pred)
    assert masked.counts["N_gt"] == plain.counts["N_gt"] == 952      # all test GT is inside this mask
    assert masked.metrics["precision"] > plain.metrics["precision"]
    assert masked.counts["TP"] == plain.counts["TP"]
