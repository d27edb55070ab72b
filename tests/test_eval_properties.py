"""Properties every correct evaluator must have (hypothesis), in all three modes where they apply."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mvbench
from mvbench.grid import WILDTRACK_GRID

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MODES = ["strict", "pyeval", "matlab"]


@st.composite
def scenes(draw, min_people=1):
    """GT on the Wildtrack grid (integer cells, >= 1 m apart within a frame) in a few frames."""
    n_frames = draw(st.integers(1, 6))
    rows = []
    for k in range(n_frames):
        n = draw(st.integers(min_people, 8))
        cells = draw(st.lists(st.tuples(st.integers(0, 11), st.integers(0, 35)), min_size=n, max_size=n, unique=True))
        for cx, cy in cells:       # 1 m lattice + jitter below 10 cm keeps people > 0.8 m apart
            jx, jy = draw(st.integers(0, 3)), draw(st.integers(0, 3))
            rows.append((1800 + 5 * k, cx * 40 + jx, cy * 40 + jy))
    a = np.array(rows, dtype=float)
    xy = WILDTRACK_GRID.cell_to_xy(a[:, 1:])
    return pd.DataFrame({"frame": a[:, 0].astype(np.int64), "x": xy[:, 0], "y": xy[:, 1]})


def _ev(gt, pred, mode, **kw):
    frames = sorted(set(gt["frame"]) | set(pred["frame"])) if mode == "strict" else None
    return mvbench.evaluate(gt, pred, compat=mode, frames=frames, grid=WILDTRACK_GRID, **kw)


@pytest.mark.parametrize("mode", MODES)
@SETTINGS
@given(gt=scenes())
def test_perfect_predictions_score_100(mode, gt):
    r = _ev(gt, gt.copy(), mode)
    assert r.metrics == {"MODA": 100.0, "MODP": 100.0, "precision": 100.0, "recall": 100.0}


@pytest.mark.parametrize("mode", ["strict", "pyeval"])
@SETTINGS
@given(gt=scenes(), seed=st.integers(0, 2 ** 31), noise=st.floats(0.0, 0.3))
def test_permuting_rows_changes_nothing(mode, gt, seed, noise):
    # (matlab is excluded on purpose: Hungarian.m's result depends on row order, see docs)
    rng = np.random.default_rng(seed)
    pred = gt.copy()
    pred[["x", "y"]] += rng.normal(0, noise, (len(gt), 2))
    pred = pd.concat([pred, pred.sample(frac=0.3, random_state=seed)], ignore_index=True)   # duplicates
    a = _ev(gt, pred, mode)
    b = _ev(gt.sample(frac=1, random_state=seed + 1), pred.sample(frac=1, random_state=seed), mode)
    assert a.counts == b.counts
    # MODP is NaN where nothing matches (hypothesis finds a noisy one-person scene): NaN both ways
    assert a.metrics == pytest.approx(b.metrics, abs=1e-9, nan_ok=True)


@pytest.mark.parametrize("mode", MODES)
@SETTINGS
@given(gt=scenes(), angle=st.floats(0, 2 * np.pi))
def test_shift_by_30cm_gives_modp_40(mode, gt, angle):
    pred = gt.copy()
    pred["x"] += 0.3 * np.cos(angle)
    pred["y"] += 0.3 * np.sin(angle)
    r = _ev(gt, pred, mode)
    # pyeval / matlab score in 2.5 cm cells, and a cell within 1e-6 of a whole number is taken as
    # it (scoring._to_cells): up to 1e-6 of the 20-cell radius, 5e-6 MODP points
    assert r.metrics["MODP"] == pytest.approx(40.0, abs=1e-6 if mode == "strict" else 1e-5)
    assert r.metrics["MODA"] == pytest.approx(100.0)


@pytest.mark.parametrize("mode", MODES)
@SETTINGS
@given(gt=scenes(), seed=st.integers(0, 2 ** 31), keep=st.floats(0.2, 1.0), n_fp=st.integers(0, 20))
def test_counts_add_up_and_moda_at_most_recall(mode, gt, seed, keep, n_fp):
    rng = np.random.default_rng(seed)
    pred = gt.sample(frac=keep, random_state=seed).copy()
    pred[["x", "y"]] += rng.normal(0, 0.2, (len(pred), 2))
    fp = pd.DataFrame({"frame": rng.choice(gt["frame"].unique(), n_fp), "x": rng.uniform(-3, 9, n_fp),
                       "y": rng.uniform(-9, 27, n_fp)})
    pred = pd.concat([pred, fp], ignore_index=True)
    r = _ev(gt, pred, mode)
    c = r.counts
    assert c["TP"] + c["FN"] == c["N_gt"] and c["TP"] + c["FP"] == c["N_pred"] == len(pred)
    assert r.metrics["MODA"] <= r.metrics["recall"] + 1e-9
    pf = r.per_frame
    assert pf["tp"].sum() == c["TP"] and pf["fp"].sum() == c["FP"] and pf["fn"].sum() == c["FN"]
    assert ((r.matches["distance"] <= 0.5 + 1e-9)).all()
    assert r.matches["gt"].is_unique and r.matches["pred"].is_unique


@pytest.mark.parametrize("mode", ["strict", "matlab"])
@SETTINGS
@given(gt=scenes(), seed=st.integers(0, 2 ** 31))
def test_far_away_fp_lowers_moda_by_100_over_n(mode, gt, seed):
    # (pyeval clamps MODA at 0, so the exact decrement holds only above 0; see the next test)
    rng = np.random.default_rng(seed)
    pred = gt.sample(frac=0.7, random_state=seed).copy()
    pred[["x", "y"]] += rng.normal(0, 0.15, (len(pred), 2))
    f = int(pred["frame"].iloc[0]) if len(pred) else int(gt["frame"].iloc[0])
    far = pd.concat([pred, pd.DataFrame({"frame": [f], "x": [50.0], "y": [50.0]})], ignore_index=True)
    a, b = _ev(gt, pred, mode), _ev(gt, far, mode)
    assert b.metrics["MODA"] == pytest.approx(a.metrics["MODA"] - 100 / a.counts["N_gt"], abs=1e-9)


def test_far_away_fp_in_pyeval_until_clamped():
    gt = pd.DataFrame({"frame": [0, 0], "x": [0.0, 2.0], "y": [0.0, 0.0]})
    pred = gt.copy()
    vals = []
    for k in range(4):
        vals.append(mvbench.evaluate(gt, pred, compat="pyeval").metrics["MODA"])
        pred = pd.concat([pred, pd.DataFrame({"frame": [0], "x": [30.0 + k], "y": [0.0]})], ignore_index=True)
    assert vals == [100.0, 50.0, 0.0, 0.0]      # 4 FPs now: matlab and strict say -100
    assert mvbench.evaluate(gt, pred, compat="matlab").metrics["MODA"] == pytest.approx(-100.0)
    assert mvbench.evaluate(gt, pred).metrics["MODA"] == pytest.approx(-100.0)


def test_threshold_inclusivity_at_exactly_half_a_metre():
    gt = pd.DataFrame({"frame": [0], "x": [0.0], "y": [0.0]})
    pred = pd.DataFrame({"frame": [0], "x": [0.5], "y": [0.0]})        # 20 cells exactly
    assert mvbench.evaluate(gt, pred).counts["TP"] == 1                 # strict: d <= r
    assert mvbench.evaluate(gt, pred, compat="matlab").counts["TP"] == 1
    assert mvbench.evaluate(gt, pred, compat="pyeval").counts["TP"] == 0     # pyeval: d < td
    # 12-16-20 triangle on the Wildtrack grid, in metres with float noise
    g = WILDTRACK_GRID.cell_to_xy([[100, 200]])
    p = WILDTRACK_GRID.cell_to_xy([[112, 216]])
    a = pd.DataFrame({"frame": [5], "x": g[:, 0], "y": g[:, 1]})
    b = pd.DataFrame({"frame": [5], "x": p[:, 0], "y": p[:, 1]})
    assert mvbench.evaluate(a, b).counts["TP"] == 1
    assert mvbench.evaluate(a, b, compat="pyeval", grid=WILDTRACK_GRID).counts["TP"] == 0
    assert mvbench.evaluate(a, b, compat="matlab", grid=WILDTRACK_GRID).counts["TP"] == 1


def test_max_matches_before_min_distance_in_strict():
    # g0 is near p0 (0.1) and p1 (0.45); g1 only near p0 (0.45): the best has 2 matches
    gt = pd.DataFrame({"frame": [0, 0], "x": [0.0, 0.55], "y": [0.0, 0.0]})
    pred = pd.DataFrame({"frame": [0, 0], "x": [0.1, -0.45], "y": [0.0, 0.0]})
    r = mvbench.evaluate(gt, pred)
    assert r.counts["TP"] == 2 and r.metrics["MODP"] == pytest.approx(100 * (2 - (0.45 + 0.45) / 0.5) / 2)


def test_edge_cases_single_line_no_gt_empty():
    gt = pd.DataFrame({"frame": [0, 0, 5], "x": [0.0, 2.0, 0.0], "y": [0.0, 0.0, 0.0]})
    one = pd.DataFrame({"frame": [0], "x": [0.1], "y": [0.0]})
    p = mvbench.evaluate(gt, one, compat="pyeval")
    assert p.crashed and any("one-line" in n for n in p.notes) and p.counts["TP"] == 1
    m = mvbench.evaluate(gt, one, compat="matlab")
    assert not m.crashed and m.metrics["recall"] == 50.0
    nogt = pd.DataFrame({"frame": [10, 10], "x": [0.0, 1.0], "y": [0.0, 0.0]})
    p = mvbench.evaluate(gt, nogt, compat="pyeval")
    assert p.crashed and p.metrics["MODA"] == 0.0
    m = mvbench.evaluate(gt, nogt, compat="matlab")
    assert m.metrics["MODA"] == -np.inf and m.metrics["recall"] == 0.0
    s = mvbench.evaluate(gt, nogt, frames=[10])
    assert np.isnan(s.metrics["recall"]) and s.metrics["MODA"] == -np.inf and s.notes
    empty = pd.DataFrame({"frame": np.zeros(0, np.int64), "x": [], "y": []})
    for mode in MODES:
        r = mvbench.evaluate(gt, empty, compat=mode, frames=[0, 5] if mode == "strict" else None)
        assert r.counts["TP"] == 0 and r.counts["N_pred"] == 0
    assert mvbench.evaluate(gt, empty, frames=[0, 5]).metrics["MODA"] == 0.0     # all 3 missed
    assert mvbench.evaluate(gt, empty, compat="pyeval").metrics["MODA"] == 0.0


def test_bad_api_arguments():
    gt = pd.DataFrame({"frame": [0], "x": [0.0], "y": [0.0]})
    with pytest.raises(mvbench.UsageError):
        mvbench.evaluate(gt, gt, compat="octave")
    with pytest.raises(mvbench.UsageError):
        mvbench.evaluate(gt, gt, radius=0)
    with pytest.raises(mvbench.UsageError, match="frame, x, y"):
        mvbench.evaluate(gt, gt.rename(columns={"x": "X"}))
    with pytest.raises(mvbench.UsageError, match="NaN"):
        mvbench.evaluate(gt, gt.assign(x=np.nan))
