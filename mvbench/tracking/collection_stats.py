"""The two-level bootstrap of a collection's tracking scores: sequences, then frames.

A resample draws as many sequences as the collection scores, with replacement, and within each
drawn sequence its frames in circular blocks (:func:`mvbench.tracking.statistics.circular_weights`,
blocks of ``block`` frames shortened per sequence to leave four blocks,
:func:`~mvbench.tracking.statistics.effective_block`). A sequence drawn twice is two independent
copies, each with its own frame draw and its own ids, as two sequences of a benchmark would be.

Within a drawn copy the metrics are what the one-dataset bootstrap computes
(:mod:`mvbench.tracking.statistics`): CLEAR MOT and MODA/MODP as weighted sums of the per-frame
events, IDF1 and HOTA recomputed on the resampled frame multiset. The copies then pool as the
point estimate pools sequences (TrackEval's ``combine_sequences``): the per-frame sums, IDTP
and HOTA's per-α TP/FN/FP, AssA·TP and LocA·TP added over the copies; ``macro`` is the mean over
the copies of each copy's metric. Every method gets the same draws, so comparisons are paired.
"""
from __future__ import annotations

import numpy as np

from mvbench.evaluation.metrics import resampled_tracking_metrics
from mvbench.evaluation.statistics import CHUNK, block_weights, p_better, percentile_ci
from mvbench.tracking.hota import ALPHAS, from_sums
from mvbench.tracking.statistics import (CI_KEYS, COMPARE_KEYS, DEFAULT_BLOCK, FRAME_COLUMNS, INTERVAL,
                                         SHIFTED_KEYS, circular_weights, effective_block, frame_sums,
                                         metrics_of_sums, shifted_ci)

#: what the JSON's ``bootstrap.levels`` says
LEVELS = "sequences, then frames in circular blocks within each drawn sequence"


def draw(n_seq: int, frames: list[int], n_boot: int, seed: int, block: int, circular: bool = True):
    """(draws, weights): ``draws[r, j]`` the j-th sequence drawn by resample r; ``weights[s]`` the
    (k_s, frames[s]) frame weights of sequence s's draws, in ``np.nonzero(draws == s)`` order."""
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n_seq, size=(n_boot, n_seq))
    weights = []
    for s in range(n_seq):
        k_all, b = int((draws == s).sum()), effective_block(block, frames[s])
        parts = [(circular_weights if circular else block_weights)(rng, frames[s], min(CHUNK, k_all - lo), b)
                 for lo in range(0, k_all, CHUNK)]
        weights.append(np.concatenate(parts) if parts else np.zeros((0, frames[s])))
    return draws, weights


def resample(preps: list, draws: np.ndarray, weights: list) -> tuple[dict, dict]:
    """(pooled, macro) per-resample metrics (``CI_KEYS``, one value per row of ``draws``) of one
    method whose sequence s was prepared as ``preps[s]``
    (:func:`mvbench.tracking.statistics.prepare_method`)."""
    from mvbench.tracking.hota import hota
    from mvbench.tracking.metrics import identity

    n_boot, n_seq = draws.shape
    radius = preps[0].radius
    tot = {k: np.zeros(n_boot) for k in FRAME_COLUMNS[1:]}
    idtp = np.zeros(n_boot)
    h_sum = {k: np.zeros((n_boot, ALPHAS.size)) for k in ("tp", "fn", "fp", "assa", "loca")}
    per = {k: np.zeros((n_boot, n_seq)) for k in CI_KEYS}
    for s, q in enumerate(preps):
        rows, cols = np.nonzero(draws == s)
        w = weights[s]
        if not rows.size:
            continue
        sums = frame_sums(q, w)
        for k, v in sums.items():
            np.add.at(tot[k], rows, v)
        for k, v in metrics_of_sums(sums, radius).items():
            per[k][rows, cols] = v
        for i, (r, c) in enumerate(zip(rows.tolist(), cols.tolist())):
            it = identity(q.fd, weights=w[i], pairs=q.id_pairs)["IDTP"]
            h = hota(q.fd, radius, weights=w[i])
            idtp[r] += it
            for key, a in (("tp", h["TP_a"]), ("fn", h["FN_a"]), ("fp", h["FP_a"]),
                           ("assa", h["AssA_a"] * h["TP_a"]), ("loca", h["LocA_a"] * h["TP_a"])):
                h_sum[key][r] += a
            one = _recomputed(it, sums["gt"][i], sums["pred"][i], h)
            for k, v in one.items():
                per[k][r, c] = v
    pooled = dict(metrics_of_sums(tot, radius))
    hp = from_sums(h_sum["tp"], h_sum["fn"], h_sum["fp"], h_sum["assa"], h_sum["loca"])
    pooled.update(_recomputed(idtp, tot["gt"], tot["pred"], hp))
    macro = {k: v.mean(axis=1) for k, v in per.items()}
    return {k: np.asarray(pooled[k], np.float64) for k in CI_KEYS}, macro


def _recomputed(idtp, n_gt, n_pr, h: dict) -> dict:
    counts = {"IDTP": idtp, "num_objects": n_gt, "num_predictions": n_pr,
              **{"hota_" + k: h[k] for k in ("HOTA", "DetA", "AssA", "LocA")}}
    return resampled_tracking_metrics(counts, SHIFTED_KEYS)


def intervals(samples: dict, point: dict, level: float) -> dict:
    """Percentile intervals; IDF1 and HOTA's shifted back by the resamples' lean (as for one dataset)."""
    return {k: (shifted_ci(samples[k], point.get(k), level) if k in SHIFTED_KEYS
                else percentile_ci(samples[k], level)) for k in CI_KEYS}


def collection_statistics(methods: list, gts: dict, radius: float, o) -> tuple[list, dict]:
    """Set each method's pooled ``ci`` and its ``collection.macro_ci``; return the paired
    comparisons (the higher pooled HOTA first as ``a``) and the bootstrap's settings."""
    from mvbench.tracking.statistics import prepare_method

    n_boot = int(o.bootstrap)
    if n_boot <= 0 or not methods:
        return [], {}
    block = DEFAULT_BLOCK if o.block is None else int(o.block)
    names = list(gts)
    draws, weights = draw(len(names), [int(gts[n].frames.size) for n in names], n_boot, int(o.seed), block)
    pooled, macro = [], []
    for m in methods:
        preps = [prepare_method(gts[n].tracks, sm.pred, radius, gts[n].frames, score=sm.score)
                 for n, sm in m.collection.per]
        p, q = resample(preps, draws, weights)
        m.ci = intervals(p, m.metrics, float(o.ci))
        m.collection.macro_ci = intervals(q, m.collection.macro, float(o.ci))
        pooled.append(p)
        macro.append(q)
    order = sorted(range(len(methods)), key=lambda i: (-np.nan_to_num(methods[i].metrics["HOTA"], nan=-1e300),
                                                       methods[i].name))
    comparisons = []
    for x, a in enumerate(order):
        for b in order[x + 1:]:
            comparisons.append({"a": methods[a].name, "b": methods[b].name,
                                "p_a_better": {k: p_better(pooled[a][k], pooled[b][k]) for k in COMPARE_KEYS},
                                "p_a_better_macro": {k: p_better(macro[a][k], macro[b][k]) for k in COMPARE_KEYS}})
    settings = {"block": block, "hota": "exact", "circular": True, "interval": INTERVAL, "levels": LEVELS}
    return comparisons, settings
