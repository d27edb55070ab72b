"""Frame-level bootstrap: confidence intervals and paired comparisons, reusing per-frame counts.

A resample draws frames with replacement; its totals are ``weights @ per_frame_counts``, so no
matching is redone. The same weight matrix (same seed) is used for every method, which makes
comparisons paired: P(MODA_A > MODA_B) is the fraction of resamples in which A beats B (ties
count one half). Optional moving blocks (``block > 1``) resample runs of consecutive frames,
for the temporal correlation of video frames.
"""
from __future__ import annotations

import numpy as np

from mvbench.evaluation.metrics import CI_METRICS, clear_mod

#: Column order of the per-frame count matrix: TP, FP, FN, N_gt, sim.


def resample_weights(n_frames: int, n_boot: int, seed: int = 0, block: int = 1) -> np.ndarray:
    """(n_boot, n_frames) counts of how often each frame is drawn; each row sums to n_frames."""
    rng = np.random.default_rng(seed)
    if n_frames == 0 or n_boot <= 0:
        return np.zeros((max(n_boot, 0), n_frames), np.int32)
    block = max(1, min(int(block), n_frames))
    if block == 1:
        idx = rng.integers(0, n_frames, size=(n_boot, n_frames), dtype=np.int32)
    else:
        n_blocks = -(-n_frames // block)
        starts = rng.integers(0, n_frames - block + 1, size=(n_boot, n_blocks), dtype=np.int32)
        idx = (starts[:, :, None] + np.arange(block)[None, None, :]).reshape(n_boot, -1)[:, :n_frames]
    flat = idx.astype(np.int64) + (np.arange(n_boot, dtype=np.int64) * n_frames)[:, None]
    w = np.bincount(flat.ravel(), minlength=n_boot * n_frames).reshape(n_boot, n_frames)
    return w.astype(np.int32)


#: Resamples drawn per chunk at most, and frames x resamples per chunk at most (the results
#: depend on the seed only, not on the chunking).
CHUNK = 64
CHUNK_CELLS = 1 << 21


def paired_bootstrap(counts: list[np.ndarray], n_boot: int, seed: int = 0, block: int = 1,
                     compat: str = "strict", extra: np.ndarray | None = None):
    """Per-resample metrics of several methods on the same resampled frames.

    ``counts[i]`` is method i's (n_frames, 5) count matrix on a common frame list. Resamples
    are drawn in chunks of :data:`CHUNK` (bounded memory: CHUNK x n_frames weights at a time).
    ``extra``: more per-frame columns (n_frames, E) resampled with the same draws; then the
    result is (metrics, their (n_boot, E) resampled totals).
    """
    if not counts:
        return []
    n_frames = counts[0].shape[0]
    n_counts = 5 * len(counts)
    stacked = np.hstack([np.asarray(c, np.float64) for c in counts]
                        + ([np.asarray(extra, np.float64)] if extra is not None else []))    # (F, 5 M [+ E])
    tot = np.zeros((n_boot, stacked.shape[1]))
    rng = np.random.default_rng(seed)
    # fewer resamples per chunk on long sequences: bounded memory (the draws are the same numbers
    # whatever the chunk size: the generator's stream is consumed row after row)
    chunk = max(1, min(CHUNK, CHUNK_CELLS // max(n_frames, 1)))
    for lo in range(0, n_boot, chunk):
        k = min(chunk, n_boot - lo)
        w = block_weights(rng, n_frames, k, block)
        tot[lo:lo + k] = w @ stacked
    out = []
    for i in range(len(counts)):
        t = tot[:, 5 * i:5 * i + 5]
        out.append(clear_mod(t[:, 0], t[:, 1], t[:, 2], t[:, 3], t[:, 4], compat))
    return out if extra is None else (out, tot[:, n_counts:])


def block_weights(rng, n_frames: int, k: int, block: int) -> np.ndarray:
    if n_frames == 0:
        return np.zeros((k, 0))
    block = max(1, min(int(block), n_frames))
    if block == 1:
        idx = rng.integers(0, n_frames, size=(k, n_frames))
    else:
        n_blocks = -(-n_frames // block)
        starts = rng.integers(0, n_frames - block + 1, size=(k, n_blocks))
        idx = (starts[:, :, None] + np.arange(block)[None, None, :]).reshape(k, -1)[:, :n_frames]
    idx += (np.arange(k) * n_frames)[:, None]
    return np.bincount(idx.ravel(), minlength=k * n_frames).reshape(k, n_frames).astype(np.float64)


def resampled_metrics(counts: np.ndarray, weights: np.ndarray, compat: str = "strict") -> dict[str, np.ndarray]:
    """Metrics (percent) of every resample: ``counts`` is (n_frames, 5): tp, fp, fn, n_gt, sim."""
    tot = weights.astype(np.float64) @ counts.astype(np.float64)       # (n_boot, 5)
    return clear_mod(tot[:, 0], tot[:, 1], tot[:, 2], tot[:, 3], tot[:, 4], compat)


def percentile_ci(samples: np.ndarray, level: float = 95.0) -> list[float | None]:
    """Percentile interval [lo, hi] at ``level`` percent; None where undefined (all NaN)."""
    s = np.asarray(samples, dtype=np.float64)
    s = s[~np.isnan(s)]
    if s.size == 0:
        return [None, None]
    a = (100.0 - level) / 2.0
    lo, hi = np.percentile(s, [a, 100.0 - a])
    return [float(lo), float(hi)]


def bootstrap_ci(counts: np.ndarray, weights: np.ndarray, level: float = 95.0,
                 compat: str = "strict") -> dict[str, list[float | None]]:
    """Percentile CIs of MODA, MODP, precision, recall."""
    m = resampled_metrics(counts, weights, compat)
    return {k: percentile_ci(m[k], level) for k in CI_METRICS}


def p_better(moda_a: np.ndarray, moda_b: np.ndarray) -> float | None:
    """Fraction of paired resamples with MODA_A > MODA_B (ties count 1/2; NaN pairs skipped)."""
    a = np.asarray(moda_a, dtype=np.float64)
    b = np.asarray(moda_b, dtype=np.float64)
    ok = ~(np.isnan(a) | np.isnan(b))
    if not ok.any():
        return None
    a, b = a[ok], b[ok]
    return float(((a > b).sum() + 0.5 * (a == b).sum()) / a.size)


def two_level_bootstrap(counts: list[list[np.ndarray]], n_boot: int, seed: int = 0, block: int = 1,
                        compat: str = "strict", extra: list[np.ndarray] | None = None) -> tuple:
    """(pooled, macro) per-resample metrics of several methods on a collection of sequences;
    with ``extra`` (one (n_frames_s, E) matrix per sequence, on the same frame lists: more
    per-frame counts, the ``--by-views`` buckets), (pooled, macro, their (n_boot, E) resampled
    totals) from the same draws (the draws do not depend on ``extra``).

    ``counts[i][s]`` is method i's (n_frames_s, 5) count matrix on sequence s's common frame list.
    A resample draws as many sequences as there are, with replacement, then within each drawn
    sequence its frames with replacement (moving blocks with ``block > 1``): the two levels of
    variation of a benchmark of sequences. Pooled metrics come from the resample's total counts,
    macro metrics are the mean over the drawn sequences of each one's metrics (GMVD's figure).
    Every method gets the same draws (same seed), so comparisons are paired.
    """
    n_seq = len(counts[0]) if counts else 0
    if not counts or n_boot <= 0 or n_seq == 0:
        return [], []
    n_m = len(counts)
    n_e = 0 if extra is None else int(np.asarray(extra[0]).shape[1])
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n_seq, size=(n_boot, n_seq))
    tot = np.zeros((n_boot, n_seq, 5 * n_m + n_e))
    for s in range(n_seq):
        parts = [np.asarray(c[s], np.float64) for c in counts] + ([] if extra is None else [np.asarray(extra[s], float)])
        stacked = np.hstack(parts)                                                  # (F_s, 5 M + E)
        where = np.nonzero(draws == s)
        k_all = where[0].size
        chunk = max(1, CHUNK_CELLS // max(stacked.shape[0], 1))
        for lo in range(0, k_all, chunk):
            k = min(chunk, k_all - lo)
            w = block_weights(rng, stacked.shape[0], k, block)
            tot[where[0][lo:lo + k], where[1][lo:lo + k]] = w @ stacked
    pooled, macro = [], []
    for i in range(n_m):
        t = tot[:, :, 5 * i:5 * i + 5]
        s = t.sum(axis=1)
        pooled.append(clear_mod(s[:, 0], s[:, 1], s[:, 2], s[:, 3], s[:, 4], compat))
        per = clear_mod(t[..., 0], t[..., 1], t[..., 2], t[..., 3], t[..., 4], compat)
        macro.append({k: v.mean(axis=1) for k, v in per.items()})
    if extra is None:
        return pooled, macro
    return pooled, macro, tot[:, :, 5 * n_m:].sum(axis=1)
