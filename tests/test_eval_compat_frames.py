"""In --compat pyeval / matlab, prediction frames with no GT at all are scored as MVDet's
evaluators score them, by default, with a warning; strict keeps refusing them.

The reference behaviour (read in hou-yz/MVDet ``pyeval/evaluateDetection.py`` + ``CLEAR_MOD_HUN.py``
and ``motchallenge-devkit/evaluateDetection.m`` + ``utils/CLEAR_MOD_HUN.m``), restated here as a
frame-level model: pyeval numbers the predicted frames 0, 1, ... and loops up to the last one that
has GT, so a frame without GT before it is all false positives and one after it is dropped; the
devkit loops over every predicted frame, so every frame without GT is all false positives.
"""
from __future__ import annotations

import numpy as np
import pytest

import mvbench
from mvbench.evaluation.run import evaluate_files

SPLIT = np.arange(1800, 2000, 5)


def _write(path, rows):
    np.savetxt(path, np.asarray(rows, np.int64).reshape(-1, 3), fmt="%d")
    return str(path)


@pytest.fixture
def files(tmp_path):
    gt = [(f, 100 + 30 * i, 200 + 40 * i) for f in SPLIT for i in range(3)]
    near = [(f, x + 2, y - 3) for f, x, y in gt if (f // 5 + x) % 4]       # some missed
    return tmp_path, _write(tmp_path / "gt.txt", gt), gt, near


def _model_fp(pred_rows, gt_rows, compat):
    """Predictions the reference counts as false positives in frames without GT, and those it drops."""
    gf = {f for f, _, _ in gt_rows}
    pf = sorted({f for f, _, _ in pred_rows})
    last = max(f for f in pf if f in gf)
    n = lambda keep: sum(1 for f, _, _ in pred_rows if f not in gf and keep(f))   # noqa: E731
    if compat == "pyeval":
        return n(lambda f: f < last), n(lambda f: f > last)
    return n(lambda f: True), 0


def _run(tmp, pred, gt, compat, **kw):
    warnings = []
    rep = evaluate_files([pred], gt=gt, dataset="wildtrack", compat=compat, bootstrap=0,
                         warn=warnings.append, **kw)
    return rep.methods[0].result, warnings


@pytest.mark.parametrize("compat", ["pyeval", "matlab"])
def test_compat_scores_trailing_frame_2000_as_the_reference_without_a_flag(files, compat):
    tmp, gt, gt_rows, near = files
    base, _ = _run(tmp, _write(tmp / "base.txt", near), gt, compat)
    rows = near + [(2000, 50, 50), (2000, 60, 60), (2000, 70, 70)]
    res, warnings = _run(tmp, _write(tmp / "pred.txt", rows), gt, compat)
    fp, dropped = _model_fp(rows, gt_rows, compat)
    assert (fp, dropped) == ((0, 3) if compat == "pyeval" else (3, 0))
    assert res.counts["FP"] == base.counts["FP"] + fp
    assert res.counts["N_pred"] == base.counts["N_pred"] + fp
    assert res.counts["TP"] == base.counts["TP"] and res.counts["FN"] == base.counts["FN"]
    msg = [w for w in warnings if "no GT at all" in w]
    assert len(msg) == 1 and "2000" in msg[0]
    assert ("drops the 3 prediction(s) of 2000" in msg[0]) if compat == "pyeval" else \
        ("counts their 3 prediction(s) as false positives" in msg[0])


@pytest.mark.parametrize("compat", ["pyeval", "matlab"])
def test_compat_scores_mid_split_frame_absent_from_gt_as_the_reference(files, compat):
    tmp, gt, gt_rows, near = files
    base, _ = _run(tmp, _write(tmp / "base.txt", near), gt, compat)
    rows = near + [(1802, 10, 10), (1802, 400, 400)]
    res, warnings = _run(tmp, _write(tmp / "pred.txt", rows), gt, compat)
    fp, dropped = _model_fp(rows, gt_rows, compat)
    assert (fp, dropped) == (2, 0)                  # both references count a frame before the last GT frame
    assert res.counts["FP"] == base.counts["FP"] + 2
    assert res.n_frames == base.n_frames + 1
    assert res.metrics["MODA"] == pytest.approx(
        100 * (1 - (res.counts["FN"] + base.counts["FP"] + 2) / res.counts["N_gt"]))
    msg = [w for w in warnings if "no GT at all" in w]
    assert len(msg) == 1 and "1802" in msg[0] and "false positives" in msg[0]


@pytest.mark.parametrize("compat", ["pyeval", "matlab"])
def test_compat_trailing_and_mid_frames_together_and_allow_extra_frames_is_a_no_op(files, compat):
    tmp, gt, gt_rows, near = files
    rows = near + [(1802, 10, 10), (2000, 50, 50), (2000, 60, 60)]
    pred = _write(tmp / "pred.txt", rows)
    res, warnings = _run(tmp, pred, gt, compat)
    same, _ = _run(tmp, pred, gt, compat, allow_extra_frames=True)
    assert same.counts == res.counts and same.metrics == res.metrics
    base, _ = _run(tmp, _write(tmp / "base.txt", near), gt, compat)
    fp, dropped = _model_fp(rows, gt_rows, compat)
    assert res.counts["FP"] == base.counts["FP"] + fp
    assert (fp, dropped) == ((1, 2) if compat == "pyeval" else (3, 0))
    msg = next(w for w in warnings if "no GT at all" in w)
    assert "1802, 2000" in msg


def test_strict_still_refuses_frames_outside_the_split(files):
    tmp, gt, _, near = files
    pred = _write(tmp / "pred.txt", near + [(2000, 50, 50), (1802, 10, 10)])
    with pytest.raises(mvbench.UsageError, match="outside the scored frames: 1802, 2000"):
        _run(tmp, pred, gt, "strict")
    res, warnings = _run(tmp, pred, gt, "strict", allow_extra_frames=True)
    assert any("dropped" in n for n in res.notes)


def test_compat_frames_without_gt_hint_split_index(files):
    tmp, gt, _, _ = files
    rows = [(i, 100, 200) for i in range(40)]
    _, warnings = _run(tmp, _write(tmp / "pred.txt", rows), gt, "matlab", no_check=True)
    msg = next(w for w in warnings if "no GT at all" in w)
    assert "--frames split-index" in msg
