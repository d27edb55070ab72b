"""Tracking statistics: the bootstrap over frames, its exactness on one resample, paired
comparisons and the report shape (mvbench.tracking.statistics)."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from mvbench.tracking.metrics import track_metrics
from mvbench.tracking.statistics import (CI_KEYS, COMPARE_KEYS, DEFAULT_BLOCK, FRAME_COLUMNS, INTERVAL, circular_weights,
                                         prepare_method, recomputed_metrics, resample, summed_metrics,
                                         track_report)


def _scene(seed=0, frames=40, tracks=12, noise=0.25, miss=0.1, swap_every=15):
    rng = np.random.default_rng(seed)
    fr = np.repeat(np.arange(frames) * 5, tracks)
    ids = np.tile(np.arange(tracks), frames)
    walk = np.cumsum(rng.normal(0, 0.3, (frames, tracks, 2)), 0) + rng.uniform(0, 12, (1, tracks, 2))
    gt = pd.DataFrame({"frame": fr, "id": ids, "x": walk[..., 0].ravel(), "y": walk[..., 1].ravel()})
    pr = gt.assign(x=gt["x"] + rng.normal(0, noise, len(gt)), y=gt["y"] + rng.normal(0, noise, len(gt)))
    pr = pr[rng.random(len(pr)) > miss]
    pr = pr.assign(id=pr["id"] + 100 * ((pr["frame"] // 5 + pr["id"] * 7) // swap_every))
    return gt, pr.reset_index(drop=True)


def _duplicated(df, frames, w):
    """The frame multiset as a sequence: frame t repeated w[t] times (copies get new frame numbers)."""
    parts = [df[df["frame"] == f].assign(frame=f + 10 ** 6 * c) for f, k in zip(frames, w) for c in range(int(k))]
    return pd.concat(parts, ignore_index=True) if parts else df.iloc[:0]


def test_one_resample_equals_the_metrics_on_the_resampled_frames():
    gt, pr = _scene(1)
    frames = np.unique(gt["frame"])
    p = prepare_method(gt, pr, 1.0, frames)
    for seed in range(3):
        w = circular_weights(np.random.default_rng(seed), frames.size, 1, 5)[0]
        ref = track_metrics(_duplicated(gt, frames, w), _duplicated(pr, frames, w), 1.0)
        got = recomputed_metrics(p, w, exact_hota=True)
        for k in ("IDF1", "IDP", "IDR", "HOTA", "DetA", "AssA", "LocA"):
            assert got[k] == pytest.approx(ref[k], abs=1e-9), k
        # CLEAR / MODA: the whole evaluation's per-frame events, summed with the weights
        s = summed_metrics(p, w[None])
        t = {c: float(w @ p.table[c]) for c in FRAME_COLUMNS[1:]}
        assert s["MOTA"][0] == pytest.approx(100 * (1 - (t["misses"] + t["switches"] + t["false_positives"]) / t["gt"]))
        fn_fp = (t["gt"] - t["det_tp"]) + (t["pred"] - t["det_tp"])
        assert s["MODA"][0] == pytest.approx(100 * (1 - fn_fp / t["gt"]))


def test_unit_weights_give_the_point_estimate():
    gt, pr = _scene(2)
    frames = np.unique(gt["frame"])
    p = prepare_method(gt, pr, 1.0, frames)
    ones = np.ones(frames.size)
    m = track_metrics(gt, pr, 1.0, frames)
    rec = recomputed_metrics(p, ones)
    s = summed_metrics(p, ones[None])
    for k in CI_KEYS:
        v = rec[k] if k in rec else s[k][0]
        assert v == pytest.approx(m[k], abs=1e-9), k
    assert int(p.table["idtp"].sum()) == p.score.counts["IDTP"]
    assert int(p.table["det_tp"].sum()) == p.score.counts["det_TP"]


def test_bootstrap_is_seeded_and_brackets_the_point_estimate():
    gt, pr = _scene(3, swap_every=60)
    a = track_report(gt, {"m": pr}, bootstrap=200, seed=5)
    b = track_report(gt, {"m": pr}, bootstrap=200, seed=5)
    c = track_report(gt, {"m": pr}, bootstrap=200, seed=6)
    assert a == b
    assert a["methods"]["m"]["ci"] != c["methods"]["m"]["ci"]
    m = a["methods"]["m"]
    for k in CI_KEYS:
        lo, hi = m["ci"][k]
        assert lo <= m["metrics"][k] + 1e-9 and m["metrics"][k] <= hi + 1e-9, k
    for k in ("MOTA", "IDF1", "HOTA", "MODA"):
        assert m["ci"][k][0] < m["ci"][k][1], k


def test_circular_weights_keep_every_frame_equally_likely():
    w = circular_weights(np.random.default_rng(0), 40, 4000, 10)
    assert (w.sum(1) == 40).all()
    assert np.abs(w.mean(0) - 1).max() < 0.1       # moving blocks give the end frames 10x less


def test_fixed_hota_matching_is_close_to_exact_recomputation(wildtrack):
    from mvbench.tracking.gt import split_jumps
    from mvbench.tracking.tracker import track

    gt, _ = split_jumps(wildtrack.ground_truth("test"), 10)
    rng = np.random.default_rng(0)
    det = gt.assign(x=gt["x"] + rng.normal(0, 0.2, len(gt)), y=gt["y"] + rng.normal(0, 0.2, len(gt)))
    det = det[rng.random(len(det)) > 0.1][["frame", "x", "y"]]
    tr = track(det, fps=10)
    p = prepare_method(gt, tr, 1.0, wildtrack.split("test"))
    (ex,), _ = resample([p], 300, 0, DEFAULT_BLOCK, "exact")
    (fx,), _ = resample([p], 300, 0, DEFAULT_BLOCK, "fixed")
    for k, tol in (("HOTA", 0.5), ("DetA", 2.5), ("AssA", 1.5), ("LocA", 0.5)):    # as docs/tracking.md states
        assert np.percentile(ex[k], [2.5, 97.5]) == pytest.approx(np.percentile(fx[k], [2.5, 97.5]), abs=tol), k
    for k in ("IDF1", "MOTA"):                      # not affected by the HOTA mode
        assert np.array_equal(ex[k], fx[k])


def test_paired_comparison_of_a_method_with_itself_is_one_half_and_a_clear_winner_one():
    gt, pr = _scene(4)
    _, bad = _scene(4, noise=0.45, miss=0.4, swap_every=3)
    r = track_report(gt, {"good": pr, "same": pr.copy(), "bad": bad}, bootstrap=100, seed=0)
    by = {(c["a"], c["b"]): c["p_a_better"] for c in r["comparisons"]}
    same = by.get(("good", "same")) or by[("same", "good")]
    assert all(same[k] == 0.5 for k in COMPARE_KEYS)
    win = by.get(("good", "bad")) or by[("same", "bad")]
    assert all(win[k] == 1.0 for k in COMPARE_KEYS)


def test_track_report_json_shape_is_stable():
    gt, pr = _scene(5)
    r = track_report(gt, {"m": pr}, bootstrap=20, seed=0, block=4, ci=90)
    assert set(r) == {"radius", "frames", "bootstrap", "methods", "comparisons"}
    assert r["bootstrap"] == {"resamples": 20, "seed": 0, "block": 4, "ci": 90.0, "hota": "exact", "circular": True,
                              "interval": INTERVAL}
    m = r["methods"]["m"]
    assert set(m) == {"metrics", "counts", "ci", "per_frame"}
    assert set(m["ci"]) == set(CI_KEYS)
    assert len(m["per_frame"]) == len(r["frames"]) and set(m["per_frame"][0]) == set(FRAME_COLUMNS)
    json.dumps(r)


def test_track_report_without_bootstrap_and_bad_settings():
    from mvbench.errors import UsageError

    gt, pr = _scene(6)
    r = track_report(gt, {"m": pr}, bootstrap=0)
    assert r["methods"]["m"]["ci"] == {} and r["comparisons"] == [] and r["bootstrap"]["hota"] is None
    for kw in ({"block": 0}, {"ci": 100}, {"bootstrap": -1}, {"hota": "fast"}):
        with pytest.raises(UsageError):
            track_report(gt, {"m": pr}, bootstrap=kw.pop("bootstrap", 5), **kw)


def test_missing_tracking_oracle_fails_in_the_main_job_and_skips_only_with_no_oracles(monkeypatch):
    from _pytest.outcomes import Failed, Skipped
    from oracles import oracle

    monkeypatch.delenv("MVBENCH_NO_ORACLES", raising=False)
    with pytest.raises(Failed):
        oracle("mvbench_no_such_oracle")
    monkeypatch.setenv("MVBENCH_NO_ORACLES", "1")
    with pytest.raises(Skipped):
        oracle("mvbench_no_such_oracle")


def test_a_short_sequence_gets_blocks_short_enough_for_intervals_that_are_not_points():
    """10 frames with the default 10-frame block would make every circular resample the
    sequence itself (the demo's intervals were points); the block is shortened to 2."""
    from mvbench.tracking.statistics import MIN_BLOCKS, effective_block, track_report

    assert effective_block(10, 40) == 10 and effective_block(10, 10) == 2 and effective_block(10, 3) == 1
    rng = np.random.default_rng(3)
    rows = [(f, i, i + 0.01 * f, 0.0) for f in range(10) for i in range(6)]
    gt = pd.DataFrame(rows, columns=["frame", "id", "x", "y"])
    keep = rng.random(len(gt)) > 0.2
    pred = gt[keep].assign(x=lambda d: d["x"] + rng.normal(0, 0.2, len(d)))
    rep = track_report(gt, {"p": pred}, bootstrap=200, seed=1)
    assert rep["bootstrap"]["block"] == 10 // MIN_BLOCKS
    lo, hi = rep["methods"]["p"]["ci"]["MOTA"]
    assert lo < hi


def test_track_ci_lean_tool_measures_the_lean_it_documents(wildtrack_root, capsys):
    """tools/studies/track_ci_lean.py (docs/tracking.md): on MVDet's Wildtrack tracks the re-fitted IDF1
    resamples lean above the point estimate, the full-sequence assignment's do not (docs: 64 %
    vs 47 % of 1 000 resamples)."""
    import re
    import sys
    from pathlib import Path
    repo = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(repo / "tools" / "studies"))
    import track_ci_lean
    tracks = repo / "leaderboard" / "predictions" / "mvdet-demo-wildtrack.tracks.csv"
    assert track_ci_lean.main([str(tracks), "--root", str(wildtrack_root), "--resamples", "200"]) == 0
    out = capsys.readouterr().out
    share = {m.group(1): float(m.group(2)) for m in re.finditer(r"^(IDF1 \([^)]*\))\s+\S+\s+\S+\s+(\S+)", out, re.M)}
    assert share["IDF1 (assignment re-fitted)"] > 0.55 and 0.35 < share["IDF1 (full-sequence assignment)"] < 0.55


def test_identity_and_hota_intervals_are_shifted_back_by_the_resamples_lean_and_clear_ones_are_not():
    """docs/tracking.md, "Intervals": IDF1/IDP/IDR/HOTA/DetA/AssA/LocA get the percentile interval
    minus (mean of resamples - point), inside [0, 100]; MOTA and the other sums keep the plain one."""
    from mvbench.evaluation.statistics import percentile_ci
    from mvbench.tracking.statistics import SHIFTED_KEYS, shifted_ci
    v = np.array([60.0, 62.0, 64.0, 66.0, 68.0])
    lo, hi = percentile_ci(v)
    assert shifted_ci(v, 61.0) == pytest.approx([lo - 3.0, hi - 3.0])
    assert shifted_ci(v, float("nan")) == [lo, hi] and shifted_ci(v, None) == [lo, hi]
    assert shifted_ci(np.array([99.0, 100.0, 100.0]), 90.0)[0] == pytest.approx(99.05 - (99 + 2 / 3 - 90))
    assert shifted_ci(np.array([1.0, 2.0]), 50.0) == [50.0 - 1.5 + 1.025, 50.0 - 1.5 + 1.975]
    assert shifted_ci(np.array([98.0, 99.0]), 99.9) == pytest.approx([98.025 + 1.4, 100.0])   # kept <= 100
    gt, pr = _scene(7, swap_every=8)
    r = track_report(gt, {"m": pr}, bootstrap=200, seed=3, block=5)
    preps = [prepare_method(gt, pr, 1.0, r["frames"])]
    samples, _ = resample(preps, 200, seed=3, block=5)
    m = r["methods"]["m"]
    for k in SHIFTED_KEYS:
        assert m["ci"][k] == pytest.approx(shifted_ci(samples[0][k], m["metrics"][k]))
    for k in ("MOTA", "MOTP", "MODA", "precision", "recall"):
        assert m["ci"][k] == pytest.approx(percentile_ci(samples[0][k]))
    lean = np.mean(samples[0]["IDF1"]) - m["metrics"]["IDF1"]
    assert lean > 0 and m["ci"]["IDF1"][1] < percentile_ci(samples[0]["IDF1"])[1]


def test_track_ci_coverage_tool_runs_and_prints_every_metric(capsys):
    """tools/studies/track_ci_coverage.py (the coverage table of docs/tracking.md), on a tiny budget."""
    import re
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools" / "studies"))
    import track_ci_coverage
    assert track_ci_coverage.main(["--clips", "3", "--truth-clips", "4", "--resamples", "30", "--frames", "20"]) == 0
    out = capsys.readouterr().out
    rows = {m.group(1): [float(x) for x in m.group(2).split(" / ")]
            for m in re.finditer(r"^(MOTA|IDF1|HOTA|DetA|AssA)\s.*?(\d\.\d{3} / \d\.\d{3} / \d\.\d{3})$", out, re.M)}
    assert set(rows) == set(track_ci_coverage.METRICS) and all(0 <= c <= 1 for v in rows.values() for c in v)
