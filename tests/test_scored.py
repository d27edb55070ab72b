"""Scored detections: AP on the ground plane, the strict threshold curve, the threshold protocol."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pandas as pd
import pytest

from conftest import need_data
from mvbench.errors import MvbenchError, UsageError
from mvbench.evaluation.matching.strict import candidate_pairs
from mvbench.evaluation.scored.ap import (ORACLE_LABEL, ap_bootstrap_ci, ap_resamples, average_precision,
                                       choose_threshold, mean_ap, oracle_threshold, prepare, threshold_curve)
from mvbench.evaluation.scored.matching import DENSE_MAX_GT, threshold_deltas
from mvbench.evaluation.scoring import evaluate
from mvbench.evaluation.statistics import resample_weights
from mvbench.evaluation.scored.threshold_protocol import protocol_record, scored_report, threshold_from_validation


def arr(*points):
    return np.array(points, np.float64).reshape(-1, 2)


# ---- an independent, slow AP: the definition as loops, exact fractions ------------------
def slow_ap(gf, gxy, pf, pxy, ps, radius=0.5):
    order = sorted(range(len(ps)), key=lambda i: (-float(ps[i]), i))
    by_frame = {}
    for g in range(len(gf)):
        by_frame.setdefault(int(gf[g]), []).append(g)               # GT of each frame, in table order
    taken, points, tp = set(), [], 0
    for n, i in enumerate(order, 1):
        best = None
        for g in by_frame.get(int(pf[i]), []):
            if g in taken:
                continue
            d = math.hypot(gxy[g][0] - pxy[i][0], gxy[g][1] - pxy[i][1])
            if d <= radius + 1e-9 and (best is None or d < best[0]):     # '<': ties keep the first GT
                best = (d, g)
        if best is not None:
            taken.add(best[1])
            tp += 1
        points.append((tp, n))
    N = len(gf)
    if N == 0:
        return float("nan")
    total = Fraction(0)
    for k in range(101):
        prec = [Fraction(t, n) for t, n in points if Fraction(t, N) >= Fraction(k, 100)]
        total += max(prec) if prec else 0
    return float(100 * total / 101)


def df(f, xy):
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    return pd.DataFrame({"frame": np.asarray(f, np.int64), "x": xy[:, 0], "y": xy[:, 1]})


def brute_force_curve_matches(gf, gxy, pf, pxy, ps, radius=0.5, frames=None):
    """The incremental curve equals strict ``evaluate`` re-run at every threshold."""
    c = threshold_curve(gf, gxy, pf, pxy, ps, radius=radius, frames=frames)
    fr = np.union1d(gf, pf) if frames is None else frames
    assert c.threshold.tolist() == sorted(set(np.asarray(ps, float).tolist()), reverse=True)
    m = c.metrics()
    for i, t in enumerate(c.threshold):
        k = np.asarray(ps) >= t
        r = evaluate(df(gf, gxy), df(np.asarray(pf)[k], np.asarray(pxy).reshape(-1, 2)[k]),
                     radius=radius, frames=fr)
        got = {"TP": int(c.TP[i]), "FP": int(c.FP[i]), "FN": int(c.FN[i]), "N_gt": c.N_gt,
               "N_pred": int(c.n_pred[i])}
        assert got == r.counts, (t, got, r.counts)
        assert m["MODA"][i] == r.metrics["MODA"]
        assert m["precision"][i] == r.metrics["precision"] or np.isnan(r.metrics["precision"])
        assert m["recall"][i] == r.metrics["recall"] or np.isnan(r.metrics["recall"])
        assert np.isclose(c.sim[i], r.frame_counts["sim"].sum(), rtol=0, atol=1e-9)
        if r.counts["TP"]:
            assert np.isclose(m["MODP"][i], r.metrics["MODP"], rtol=1e-12, atol=1e-9)
    return c


def random_case(rng, crowded=False):
    nf = int(rng.integers(1, 4))
    ng = int(rng.integers(0, 30 if crowded else 12))
    npr = int(rng.integers(0, 40 if crowded else 15))
    side = 1.5 if crowded else 6.0
    gf = rng.integers(0, nf, ng)
    gxy = rng.random((ng, 2)) * side
    if ng and rng.random() < 0.6:                                 # predictions near GT
        pick = rng.integers(0, ng, npr)
        pf, pxy = gf[pick], gxy[pick] + rng.normal(0, 0.25, (npr, 2))
    else:
        pf, pxy = rng.integers(0, nf, npr), rng.random((npr, 2)) * side
    if rng.random() < 0.3:                                        # points on the 2.5 cm grid: exact 0.5 m
        gxy, pxy = np.round(gxy * 40) / 40, np.round(pxy * 40) / 40
    ps = np.round(rng.random(npr), 1 if rng.random() < 0.7 else 3)   # many ties
    return gf, gxy, pf, pxy, ps


# ---- AP: hand-made cases ------------------------------------------------------------------
def test_ap_hand_case_with_a_false_positive_between_two_hits():
    # after each prediction (score order): (P 1, R 1/2), (P 1/2, R 1/2), (P 2/3, R 1)
    # levels 0..50 -> max precision at recall >= level = 1; levels 51..100 -> 2/3
    # AP = (51 * 1 + 50 * 2/3) / 101 = 83.498 %
    r = average_precision([0, 0], arr((0, 0), (10, 0)), [0, 0, 0], arr((0.1, 0), (5, 5), (10, 0.2)),
                          [0.9, 0.8, 0.7])
    assert r.AP == pytest.approx(100 * (51 + 50 * 2 / 3) / 101, abs=1e-12)
    assert r.counts == {"TP": 2, "FP": 1, "N_gt": 2, "N_pred": 3}


def test_ap_score_ties_follow_file_order():
    # one GT; two predictions of score 0.5, the far one (a miss) first in the file:
    # points (P 0, R 0), (P 1/2, R 1) -> every level's max precision is 1/2 -> AP 50 %
    far_first = average_precision([0], arr((0, 0)), [0, 0], arr((5, 5), (0, 0)), [0.5, 0.5])
    assert far_first.AP == pytest.approx(50.0)
    # the hit first: (P 1, R 1), (P 1/2, R 1) -> AP 100 %
    hit_first = average_precision([0], arr((0, 0)), [0, 0], arr((0, 0), (5, 5)), [0.5, 0.5])
    assert hit_first.AP == pytest.approx(100.0)


def test_ap_distance_ties_go_to_the_gt_that_comes_first():
    # prediction 1 is 0.3 m from both GT and takes the first listed; prediction 2 (0.3 m from
    # the GT at y = 0.3 only, 0.9 m from the other) then finds it taken.
    gt = arr((0, 0.3), (0, -0.3))
    pr = arr((0, 0), (0, 0.6))
    # GT (0, 0.3) first: (P 1, R 1/2), (P 1/2, R 1/2) -> levels 0..50 give 1, 51..100 give 0
    assert average_precision([0, 0], gt, [0, 0], pr, [0.9, 0.8]).AP == pytest.approx(100 * 51 / 101)
    # GT (0, -0.3) first: prediction 1 takes it, prediction 2 takes the other -> AP 100 %
    assert average_precision([0, 0], gt[::-1], [0, 0], pr, [0.9, 0.8]).AP == pytest.approx(100.0)


def test_ap_is_greedy_not_optimal():
    # the first prediction takes the nearer GT (0.35 m vs 0.45 m); the second (0.3 m from that
    # GT, 1.1 m from the other) is then a false positive although a perfect matching exists
    gt = arr((0, 0), (0.8, 0))
    pr = arr((0.35, 0), (-0.3, 0))
    r = average_precision([0, 0], gt, [0, 0], pr, [0.9, 0.8])
    assert r.AP == pytest.approx(100 * 51 / 101)
    assert threshold_curve([0, 0], gt, [0, 0], pr, [0.9, 0.8]).TP.tolist() == [1, 2]


def test_ap_recall_levels_are_compared_exactly():
    # one hit out of 3 GT: recall 1/3 reaches levels 0..33 (100 * 1 >= 3 k), precision 1
    r = average_precision([0, 0, 0], arr((0, 0), (5, 0), (10, 0)), [0], arr((0, 0)), [1.0])
    assert r.AP == pytest.approx(100 * 34 / 101)
    # 29 hits of 100 GT: recall 0.29 must reach level 0.29 (a float comparison can miss it)
    g = arr(*[(2.0 * i, 0.0) for i in range(100)])
    r = average_precision(np.zeros(100), g, np.zeros(29), g[:29], np.ones(29))
    assert r.AP == pytest.approx(100 * 30 / 101)


def test_ap_match_at_exactly_the_radius():
    r = average_precision([0], arr((0, 0)), [0], arr((0.5, 0)), [1.0], radius=0.5)
    assert r.AP == pytest.approx(100.0)
    assert average_precision([0], arr((0, 0)), [0], arr((0.525, 0)), [1.0]).AP == 0.0


def test_ap_matches_only_within_a_frame():
    r = average_precision([1], arr((0, 0)), [2], arr((0, 0)), [1.0])
    assert r.AP == 0.0 and r.counts["TP"] == 0


def test_ap_empty_cases():
    e = np.zeros(0)
    assert average_precision([0], arr((0, 0)), e, arr(), e).AP == 0.0          # GT, no predictions
    assert math.isnan(average_precision(e, arr(), [0], arr((0, 0)), [1.0]).AP)  # no GT: undefined
    assert math.isnan(average_precision(e, arr(), e, arr(), e).AP)
    m = mean_ap(e, arr(), e, arr(), e)
    assert math.isnan(m["mAP"]) and set(m) == {"AP@0.25", "AP@0.5", "AP@1", "mAP"}


def test_mean_ap_averages_the_three_radii():
    # a hit 0.4 m away: a miss + false positive at 0.25 m (AP 0), a hit at 0.5 and 1 m (AP 100)
    m = mean_ap([0], arr((0, 0)), [0], arr((0.4, 0)), [1.0])
    assert m == pytest.approx({"AP@0.25": 0.0, "AP@0.5": 100.0, "AP@1": 100.0, "mAP": 200 / 3})


def test_ap_agrees_with_a_slow_independent_implementation_on_random_cases():
    rng = np.random.default_rng(13)
    for case in range(150):
        gf, gxy, pf, pxy, ps = random_case(rng, crowded=case % 3 == 0)
        for radius in (0.5, 1.0):
            got = average_precision(gf, gxy, pf, pxy, ps, radius=radius).AP
            want = slow_ap(gf, gxy, pf, pxy, ps, radius)
            assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want, abs=1e-9), case


# ---- AP bootstrap ---------------------------------------------------------------------------
def test_ap_bootstrap_resample_equals_ap_of_the_resampled_frames():
    rng = np.random.default_rng(5)
    gf, gxy, pf, pxy, ps = random_case(rng)
    gf, pf = gf * 0 + rng.integers(0, 6, gf.size), pf * 0 + rng.integers(0, 6, pf.size)
    ap = average_precision(gf, gxy, pf, pxy, ps, frames=range(6))
    W = resample_weights(6, 20, seed=3)
    samples = ap_resamples(ap, W)
    frames = np.arange(6)
    for b in range(20):
        # the resampled data set: copy c of frame f becomes frame 10 f + c; predictions in file
        # order (original row, copy), so score ties keep the original order, copies side by side
        g = [(10 * f + c, gxy[i]) for i, f in enumerate(gf) for c in range(W[b, frames == f][0])]
        p = [(10 * f + c, pxy[i], ps[i]) for i, f in enumerate(pf) for c in range(W[b, frames == f][0])]
        want = slow_ap([x[0] for x in g], [x[1] for x in g], [x[0] for x in p], [x[1] for x in p],
                       [x[2] for x in p])
        assert (math.isnan(want) and math.isnan(samples[b])) or samples[b] == pytest.approx(want, abs=1e-9)


def _noisy_scored(seed: int, frames: int, per_frame: int, side: float, noise: float):
    """GT frames and points (``per_frame`` a frame, uniform in a ``side`` m square) and one scored
    prediction per GT point, moved by ``noise`` m, with a uniform random score."""
    rng = np.random.default_rng(seed)
    gf = np.repeat(np.arange(frames), per_frame)
    gxy = rng.random((gf.size, 2)) * side
    pxy = gxy + rng.normal(0, noise, gxy.shape)
    return gf, gxy, pxy, rng.random(gf.size)


def test_ap_bootstrap_ci_is_seeded_and_brackets_ap():
    gf, gxy, pxy, ps = _noisy_scored(7, 40, 5, 10, 0.2)
    ap = average_precision(gf, gxy, gf, pxy, ps)
    a = ap_bootstrap_ci(ap, n_boot=200, seed=1)
    assert a == ap_bootstrap_ci(ap, n_boot=200, seed=1)
    assert a != ap_bootstrap_ci(ap, n_boot=200, seed=2)
    assert a[0] <= ap.AP <= a[1]
    assert ap_bootstrap_ci(ap, n_boot=0) == [None, None]


# ---- threshold curve: exact against strict scoring at each threshold -------------------------
def test_curve_equals_strict_scoring_at_every_threshold_on_random_cases():
    rng = np.random.default_rng(11)
    for case in range(160):
        gf, gxy, pf, pxy, ps = random_case(rng, crowded=case % 2 == 0)
        brute_force_curve_matches(gf, gxy, pf, pxy, ps, radius=1.0 if case % 5 == 0 else 0.5)


def _deltas(gf, gxy, pf, pxy, ps, radius, dense_max_gt):
    inp = prepare(gf, gxy, pf, pxy, ps, np.unique(np.r_[gf, pf]), "error")
    gi, pj, d = candidate_pairs(inp.gt_fi, inp.gt_xy, inp.pr_fi, inp.pr_xy, radius)
    sim = np.clip(1.0 - d / radius, 0.0, 1.0)
    return threshold_deltas(gi, pj, d, sim, inp.rank, inp.score.size, dense_max_gt=dense_max_gt)


def test_curve_incremental_search_equals_the_dense_bellman_ford():
    # the dense Bellman-Ford (every block dense: the algorithm before the incremental search)
    # is the oracle; every block through the Dijkstra search, and the default split, must give
    # the same TP change per prediction, and the same similarity change to the bit where no two
    # matchings have equal distance (off the grid); on the 2.5 cm grid equal-distance optima
    # may differ, so the summed similarity agrees to rounding
    rng = np.random.default_rng(23)
    for case in range(80):
        exact = case % 4 == 2
        if case % 2:
            gf, gxy, pf, pxy, ps = random_case(rng, crowded=True)
        else:                                                      # one or two big components
            ng, npr = int(rng.integers(20, 60)), int(rng.integers(20, 75))
            nf, side = int(rng.integers(1, 3)), float(rng.choice([1.0, 2.0, 3.0]))
            gf, pf = rng.integers(0, nf, ng), rng.integers(0, nf, npr)
            gxy, pxy = rng.random((ng, 2)) * side, rng.random((npr, 2)) * side
            if not exact:
                gxy, pxy = np.round(gxy * 40) / 40, np.round(pxy * 40) / 40
            ps = np.round(rng.random(npr), 2)
        radius = 1.0 if case % 5 == 0 else 0.5
        dense = _deltas(gf, gxy, pf, pxy, ps, radius, np.inf)
        for split in (0, DENSE_MAX_GT):
            dtp, dsim = _deltas(gf, gxy, pf, pxy, ps, radius, split)
            assert np.array_equal(dtp, dense[0]), case
            if exact:
                assert np.array_equal(dsim, dense[1]), case
            np.testing.assert_allclose(np.cumsum(dsim), np.cumsum(dense[1]), rtol=0, atol=1e-12)


def test_curve_of_one_crowded_frame_equals_strict_scoring():
    # 700 GT and 700 predictions in 2 m x 2 m: one component (the dense search took ~16 s)
    rng = np.random.default_rng(5)
    n = 700
    gf, gxy, pf, pxy, ps = (np.zeros(n, np.int64), rng.random((n, 2)) * 2, np.zeros(n, np.int64),
                            rng.random((n, 2)) * 2, np.round(rng.random(n), 3))
    curve = threshold_curve(gf, gxy, pf, pxy, ps)
    for t in (0.5, float(ps.min())):
        keep = ps >= t
        r = evaluate(df(gf, gxy), df(pf[keep], pxy[keep]))
        point = curve.at(t)
        assert (point["TP"], point["FP"], point["FN"]) == (r.counts["TP"], r.counts["FP"], r.counts["FN"])
        assert point["MODP"] == pytest.approx(r.metrics["MODP"], abs=1e-9)


@pytest.fixture(scope="module")
def mvdet_scored(wildtrack):
    """The real MVDet test file with seeded synthetic scores (ties: 2 decimals), and the test GT."""
    from mvbench.evaluation.files.readers import read_detections

    pred = read_detections(need_data("predictions", "mvdet_wildtrack", "test-demo.txt"), grid=wildtrack.grid)
    gt = wildtrack.ground_truth("test")
    score = np.round(np.random.default_rng(0).random(len(pred)), 2)
    return gt, pred, score


def _arrays(t, score=None):
    out = [t["frame"].to_numpy(), t[["x", "y"]].to_numpy()]
    return out if score is None else out + [score]


def test_curve_equals_strict_scoring_at_every_threshold_on_real_mvdet(mvdet_scored):
    gt, pred, score = mvdet_scored
    frames = np.arange(1800, 2000, 5)
    c = brute_force_curve_matches(*_arrays(gt), *_arrays(pred, score), frames=frames)
    assert c.threshold.size > 50 and c.N_gt == len(gt)
    full = evaluate(gt, pred, frames=frames)                     # lowest threshold = the whole file
    assert c.point(c.threshold.size - 1)["MODA"] == full.metrics["MODA"]


def test_ap_agrees_with_the_slow_implementation_on_real_mvdet(mvdet_scored):
    gt, pred, score = mvdet_scored
    for radius in (0.25, 0.5, 1.0):
        got = average_precision(*_arrays(gt), *_arrays(pred, score), radius=radius).AP
        assert got == pytest.approx(slow_ap(*_arrays(gt), *_arrays(pred, score), radius), abs=1e-9)
        assert 0 < got < 100


def test_curve_at_any_threshold_equals_strict_scoring(mvdet_scored):
    gt, pred, score = mvdet_scored
    frames = np.arange(1800, 2000, 5)
    c = threshold_curve(*_arrays(gt), *_arrays(pred, score), frames=frames)
    for t in (0.0, 0.333, 0.5, 0.905, 0.99, 1.5):
        k = score >= t
        r = evaluate(gt, pred[k], frames=frames)
        p = c.at(t)
        assert {k2: p[k2] for k2 in r.counts} == r.counts and p["threshold"] == t
        assert p["MODA"] == r.metrics["MODA"]


def test_curve_without_predictions_or_gt():
    e = np.zeros(0)
    c = threshold_curve([0, 0], arr((0, 0), (1, 1)), e, arr(), e)
    assert c.threshold.size == 0 and c.N_gt == 2
    assert c.at(0.5)["N_pred"] == 0 and c.at(0.5)["MODA"] == 0.0
    c = threshold_curve(e, arr(), [0], arr((0, 0)), [0.7])
    assert c.threshold.tolist() == [0.7] and c.FP.tolist() == [1] and c.metrics()["MODA"][0] == -np.inf
    assert c.to_dict()["MODA"] == [None]


def test_curve_rejects_bad_scores_and_extra_frames():
    with pytest.raises(UsageError, match="NaN or infinite scores"):
        threshold_curve([0], arr((0, 0)), [0], arr((0, 0)), [np.nan])
    with pytest.raises(UsageError, match="scores for"):
        threshold_curve([0], arr((0, 0)), [0], arr((0, 0)), [0.5, 0.6])
    with pytest.raises(UsageError, match="outside the scored frames"):
        threshold_curve([0], arr((0, 0)), [3], arr((0, 0)), [0.5], frames=[0])
    c = threshold_curve([0], arr((0, 0)), [0, 3], arr((0, 0), (1, 1)), [0.5, 0.9], frames=[0],
                        extra_frames="drop")
    assert c.threshold.tolist() == [0.5] and c.TP.tolist() == [1]
    assert c.notes == ["1 prediction(s) in 1 frame(s) outside the scored frames (dropped)"]
    with pytest.raises(UsageError, match="radius"):
        threshold_curve([0], arr((0, 0)), [0], arr((0, 0)), [0.5], radius=0)


# ---- oracle and choosing -------------------------------------------------------------------
def tie_case():
    # 2 GT. t = 0.9: 1 hit -> FN 1, FP 0, MODA 50; t = 0.5: + a false positive -> MODA 0;
    # t = 0.3: + the second hit -> FN 0, FP 1, MODA 50 again (a tie: the higher t wins)
    return [0, 0], arr((0, 0), (5, 0)), [0, 0, 0], arr((0, 0), (9, 9), (5, 0)), [0.9, 0.5, 0.3]


def test_oracle_is_the_best_moda_ties_to_the_higher_threshold_and_labelled():
    c = threshold_curve(*tie_case())
    assert c.metrics()["MODA"].tolist() == [50.0, 0.0, 50.0]
    o = oracle_threshold(c)
    assert o["threshold"] == 0.9 and o["MODA"] == 50.0 and o["label"] == ORACLE_LABEL
    assert "not a result" in ORACLE_LABEL


def test_choose_threshold_is_the_best_validation_moda_ties_higher():
    assert choose_threshold(threshold_curve(*tie_case())) == 0.9
    e = np.zeros(0)
    assert choose_threshold(threshold_curve([0], arr((0, 0)), e, arr(), e)) is None


# ---- protocol -------------------------------------------------------------------------------
def test_protocol_records():
    assert protocol_record("fixed", 0.4) == {"protocol": "fixed", "value": 0.4, "val_file": None, "val_frames": None}
    assert protocol_record("unknown")["value"] is None
    rec = protocol_record("validation", 0.6, "ab" * 32, [1795, 1620])
    assert rec["val_frames"] == [1620, 1795]
    for bad in (dict(protocol="best"), dict(protocol="fixed"), dict(protocol="fixed", value=np.inf),
                dict(protocol="validation", value=0.5), dict(protocol="unknown", value=0.5),
                dict(protocol="fixed", value=0.5, val_frames=[1])):
        with pytest.raises(MvbenchError):
            protocol_record(**bad)


def _synthetic_preds(gt, seed, frames):
    """GT + 10 cm noise with high scores, 10 % missed, false positives with lower scores (metres)."""
    rng = np.random.default_rng(seed)
    g = gt[gt["frame"].isin(frames)]
    keep = rng.random(len(g)) > 0.1
    f = np.concatenate([g["frame"].to_numpy()[keep], rng.choice(frames, 60)])
    xy = np.vstack([g[["x", "y"]].to_numpy()[keep] + rng.normal(0, 0.1, (int(keep.sum()), 2)),
                    rng.random((60, 2)) * [12, 36] + [-3, -9]])
    s = np.round(np.concatenate([rng.uniform(0.4, 1, int(keep.sum())), rng.uniform(0, 0.7, 60)]), 2)
    return f, xy, s


def test_validation_threshold_never_depends_on_the_test_file(wildtrack, mvdet_scored):
    train = sorted(wildtrack.split("train"))
    val_frames = train[-len(train) // 10:]                       # the baseline's last 10 %
    gt_all = wildtrack.ground_truth("train")
    vgt = gt_all[gt_all["frame"].isin(val_frames)]
    rec, vcurve = threshold_from_validation(*_arrays(vgt), *_synthetic_preds(gt_all, 1, val_frames),
                                            val_frames, val_file="0" * 64)
    assert rec["protocol"] == "validation" and rec["value"] == choose_threshold(vcurve)
    gt, pred, score = mvdet_scored
    test_frames = np.arange(1800, 2000, 5)
    a = scored_report(*_arrays(gt), *_arrays(pred, score), frames=test_frames, validation=rec)
    other = np.random.default_rng(9).random(len(pred))                 # another test file
    b = scored_report(*_arrays(gt), pred["frame"].to_numpy()[::2], pred[["x", "y"]].to_numpy()[::2],
                      other[::2], frames=test_frames, validation=rec)
    assert a["threshold"] == b["threshold"] == rec
    assert a["oracle"]["threshold"] != b["oracle"]["threshold"]
    t = rec["value"]
    assert a["at_threshold"]["MODA"] == evaluate(gt, pred[score >= t], frames=test_frames).metrics["MODA"]


def test_validation_frames_may_not_overlap_the_scored_frames():
    rec = protocol_record("validation", 0.5, "0" * 64, [0, 1])
    with pytest.raises(UsageError, match="also scored"):
        scored_report([1], arr((0, 0)), [1], arr((0, 0)), [0.7], validation=rec)
    with pytest.raises(UsageError, match="the record threshold_from_validation returns"):
        scored_report([1], arr((0, 0)), [1], arr((0, 0)), [0.7], validation={"value": 0.5})
    with pytest.raises(UsageError, match="not a validation protocol"):
        scored_report([1], arr((0, 0)), [1], arr((0, 0)), [0.7], validation=protocol_record("fixed", 0.5))
    with pytest.raises(UsageError, match="exclude each other"):
        scored_report([1], arr((0, 0)), [1], arr((0, 0)), [0.7], threshold=0.5, validation=rec)


def test_validation_needs_predictions_and_gt_on_its_frames():
    with pytest.raises(UsageError, match="no predictions on the 1 validation frames"):
        threshold_from_validation([0], arr((0, 0)), [5], arr((0, 0)), [0.5], [0], val_file="0" * 64)
    with pytest.raises(UsageError, match="no ground truth"):
        threshold_from_validation([5], arr((0, 0)), [0], arr((0, 0)), [0.5], [0], val_file="0" * 64)
    with pytest.raises(UsageError, match="no validation frames"):
        threshold_from_validation([0], arr((0, 0)), [0], arr((0, 0)), [0.5], [], val_file="0" * 64)


def test_scored_report_fixed_and_unknown_protocols():
    gf, gxy, pf, pxy, ps = tie_case()
    fixed = scored_report(gf, gxy, pf, pxy, ps, threshold=0.4, n_boot=50)
    assert fixed["threshold"]["protocol"] == "fixed" and fixed["at_threshold"]["TP"] == 1
    assert fixed["at_threshold"]["FP"] == 1 and len(fixed["AP_CI"]) == 2
    unknown = scored_report(gf, gxy, pf, pxy, ps)
    assert unknown["threshold"]["protocol"] == "unknown" and unknown["at_threshold"]["N_pred"] == 3
    assert unknown["AP"] == average_precision(gf, gxy, pf, pxy, ps).AP
    assert {k: unknown[k] for k in ("AP@0.25", "AP@0.5", "AP@1", "mAP")} == mean_ap(gf, gxy, pf, pxy, ps)
    assert unknown["oracle"]["threshold"] == 0.9 and unknown["curve"]["threshold"] == [0.9, 0.5, 0.3]


# ---- picture --------------------------------------------------------------------------------
def test_plot_curves_writes_one_png_and_never_overwrites(tmp_path):
    pytest.importorskip("matplotlib")
    from mvbench.errors import OutputExistsError
    from mvbench.evaluation.scored.curves_plot import plot_curves

    c1 = threshold_curve(*tie_case())
    gf, gxy, pf, pxy, ps = tie_case()
    c2 = threshold_curve(gf, gxy, pf, pxy, [0.2, 0.8, 0.6])
    out = tmp_path / "curves.png"
    plot_curves({"A": c1, "B": c2}, {"A": 0.5, "B": 0.6}, {"A": 0.9, "B": 0.6}, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(OutputExistsError):
        plot_curves({"A": c1}, 0.5, 0.9, out)
    plot_curves({"A": c1}, None, 0.9, out, force=True)
    with pytest.raises(UsageError, match="nothing to plot"):
        plot_curves({}, None, None, tmp_path / "x.png")


def test_ap_bootstrap_draws_the_same_frames_as_the_moda_bootstrap():
    from mvbench.evaluation.scored.ap import _resampled_aps
    from mvbench.evaluation.statistics import CHUNK, block_weights, paired_bootstrap, resampled_metrics

    gf, gxy, pxy, ps = _noisy_scored(3, 30, 4, 8, 0.3)
    ap = average_precision(gf, gxy, gf, pxy, ps)
    counts = evaluate(df(gf, gxy), df(gf, pxy)).counts_matrix()
    n_boot, seed, block = 150, 4, 2
    draw = np.random.default_rng(seed)
    W = np.vstack([block_weights(draw, 30, min(CHUNK, n_boot - lo), block) for lo in range(0, n_boot, CHUNK)])
    # W are the MODA bootstrap's resamples ...
    assert np.array_equal(resampled_metrics(counts, W)["MODA"], paired_bootstrap([counts], n_boot, seed, block)[0]["MODA"])
    # ... and the AP bootstrap evaluates AP on exactly those
    assert np.array_equal(np.concatenate(list(_resampled_aps(ap, n_boot, seed, block))), ap_resamples(ap, W))
