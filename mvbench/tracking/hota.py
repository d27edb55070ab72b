"""HOTA, DetA, AssA, LocA as TrackEval's ``HOTA`` metric class computes them, on the ground plane.

Similarity of a GT / prediction pair: s = max(0, 1 - d / radius). TrackEval's two passes:
(1) an association-weighted alignment between ids from the per-frame normalised similarities;
(2) per frame, a Hungarian solve maximising alignment x similarity, then for each
α = 0.05, 0.10, ..., 0.95 the matched pairs with s >= α count as true positives. The first pass
is vectorised over all pairs; the solver runs only on frames where a GT or a prediction has
more than one positive pair (elsewhere every positive pair is in every optimum).
"""
from __future__ import annotations

import numpy as np

from mvbench.evaluation.files.frameset import distinct
from mvbench.tracking.clear import FrameData

#: TrackEval's localisation thresholds α (``np.arange(0.05, 0.99, 0.05)``: the same floats).
ALPHAS = np.arange(0.05, 0.99, 0.05)
_EPS = np.finfo("float").eps


def hota(fd: FrameData, radius: float, weights=None, fixed=None) -> dict:
    """HOTA, DetA, AssA, LocA (fractions, averaged over α) and the per-α arrays.

    ``weights``: how many times each evaluated frame counts (a bootstrap resample: the metric of
    the frame multiset, every sum over frames weighted); None = once each. ``fixed``: with
    weights, keep these :func:`matches` instead of re-solving the frames."""
    if weights is not None:
        return _weighted(fd, radius, np.asarray(weights, np.float64), fixed)
    n_gt, n_pr = fd.g_id.size, fd.p_id.size
    k = ALPHAS.size
    if n_pr == 0 or n_gt == 0:            # TrackEval's early return: LocA 1, the rest 0
        zero = np.zeros(k)
        return {"HOTA": 0.0, "DetA": 0.0, "AssA": 0.0, "LocA": 1.0, "HOTA_a": zero, "DetA_a": zero,
                "AssA_a": zero, "LocA_a": np.ones(k), "TP_a": zero, "FN_a": zero + n_gt, "FP_a": zero + n_pr}
    s = np.maximum(0.0, 1.0 - fd.d / radius)
    keep = s > 0
    gi, pj, s = fd.gi[keep], fd.pj[keep], s[keep]
    score = _alignment(fd, gi, pj, s) * s
    mg, mp, ms = _matches(fd, gi, pj, score, s)
    tp = (ms[None, :] >= ALPHAS[:, None] - _EPS)                  # (α, match)
    n_tp = tp.sum(1).astype(np.float64)
    fn, fp = n_gt - n_tp, n_pr - n_tp
    loca = np.maximum(1e-10, (tp * ms[None, :]).sum(1)) / np.maximum(1e-10, n_tp)
    assa = _association(fd, mg, mp, tp, n_tp)
    deta = n_tp / np.maximum(1, n_tp + fn + fp)
    h = np.sqrt(deta * assa)
    return {"HOTA": float(h.mean()), "DetA": float(deta.mean()), "AssA": float(assa.mean()),
            "LocA": float(loca.mean()), "HOTA_a": h, "DetA_a": deta, "AssA_a": assa, "LocA_a": loca,
            "TP_a": n_tp, "FN_a": fn, "FP_a": fp}


def _alignment(fd: FrameData, gi, pj, s, gw=None, pw=None) -> np.ndarray:
    """TrackEval's global alignment score between the GT id and the prediction id of each pair
    (computed over the id pairs that co-occur, never as a dense ids x ids matrix); ``gw``/``pw``
    weight each GT / prediction row (its frame's weight)."""
    row = np.bincount(gi, weights=s, minlength=fd.g_id.size)
    col = np.bincount(pj, weights=s, minlength=fd.p_id.size)
    denom = row[gi] + col[pj] - s
    iou = np.where(denom > 0 + _EPS, s / np.where(denom > 0, denom, 1.0), 0.0)
    g, p = fd.g_id[gi], fd.p_id[pj]
    uniq, inv = np.unique(g * fd.n_pid + p, return_inverse=True)
    pot = np.bincount(inv, weights=iou if gw is None else iou * gw[gi], minlength=uniq.size)
    gc = np.bincount(fd.g_id, weights=gw, minlength=fd.n_gid).astype(np.float64)
    tc = np.bincount(fd.p_id, weights=pw, minlength=fd.n_pid).astype(np.float64)
    return (pot / (gc[uniq // fd.n_pid] + tc[uniq % fd.n_pid] - pot))[inv]


def _matches(fd: FrameData, gi, pj, score, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-frame maximum-score matching: (GT rows, prediction rows, similarities) of the pairs."""
    ng = np.bincount(gi, minlength=fd.g_id.size)
    npr = np.bincount(pj, minlength=fd.p_id.size)
    lone = (ng[gi] == 1) & (npr[pj] == 1)
    contested = distinct(fd.g_fi[gi[~lone]])
    in_contested = np.isin(fd.g_fi[gi], contested)
    out = [(gi[~in_contested], pj[~in_contested], s[~in_contested])]
    sel = np.flatnonzero(in_contested)
    k = np.searchsorted(contested, fd.g_fi[gi[sel]])             # each pair's contested frame
    gs, ps = fd.g_start, fd.p_start
    rows, cols = gs[contested + 1] - gs[contested], ps[contested + 1] - ps[contested]
    size = rows * cols
    first = np.searchsorted(k, np.arange(contested.size + 1))      # frame a: pairs first[a]:first[a + 1]
    a = 0
    while a < contested.size:                   # frames in batches of about _BATCH matrix entries
        b = a + max(1, int(np.searchsorted(np.cumsum(size[a:]), _BATCH, side="right")))
        out.append(_solve_frames(gi, pj, score, s, sel[first[a]:first[b]], k[first[a]:first[b]] - a,
                                 gs[contested[a:b]], ps[contested[a:b]], rows[a:b], cols[a:b]))
        a = b
    return tuple(np.concatenate(x) for x in zip(*out))


#: matrix entries of the frames :func:`_solve_frames` fills at once (bounded temporaries)
_BATCH = 1 << 20


def _solve_frames(gi, pj, score, s, q, fk, g0, p0, rows, cols):
    """TrackEval's Hungarian solve of each of some contested frames: ``q`` their pairs, ``fk``
    each pair's frame among them, ``g0``/``p0`` the frames' first GT / prediction rows,
    ``rows``/``cols`` their sizes. Each frame's dense matrix is ``-(alignment x similarity)``
    with -0.0 where no pair is (the very matrix ``linear_sum_assignment(-score_mat)`` gets); the
    matrices are filled at once in one buffer, the solver reads a view of each. Returns the
    matched pairs with a positive similarity, frame after frame in the solver's order."""
    from mvbench.evaluation.matching.lsap import solve

    off = np.zeros(rows.size + 1, np.int64)
    np.cumsum(rows * cols, out=off[1:])
    at = off[fk] + (gi[q] - g0[fk]) * cols[fk] + (pj[q] - p0[fk])
    neg = np.full(int(off[-1]), -0.0)
    neg[at] = -score[q]
    sim = np.zeros(int(off[-1]))
    sim[at] = s[q]
    rs, cs = [], []
    for a in range(rows.size):
        r, c = solve(neg[off[a]:off[a + 1]].reshape(int(rows[a]), int(cols[a])))
        rs.append(r)
        cs.append(c)
    r, c = np.concatenate(rs), np.concatenate(cs)
    fa = np.repeat(np.arange(rows.size), [x.size for x in rs])
    flat = off[fa] + r * cols[fa] + c
    ok = sim[flat] > 0
    return r[ok] + g0[fa[ok]], c[ok] + p0[fa[ok]], sim[flat[ok]]


def _association(fd: FrameData, mg, mp, tp, n_tp, gw=None, pw=None) -> np.ndarray:
    """AssA per α: Σ over id pairs of matches² / max(1, |gt id| + |pred id| - matches), / TP."""
    gc = np.bincount(fd.g_id, weights=gw, minlength=fd.n_gid).astype(np.float64)
    tc = np.bincount(fd.p_id, weights=pw, minlength=fd.n_pid).astype(np.float64)
    code = fd.g_id[mg] * fd.n_pid + fd.p_id[mp]
    uniq, inv = np.unique(code, return_inverse=True)
    ug, up = uniq // fd.n_pid, uniq % fd.n_pid
    out = np.zeros(ALPHAS.size)
    for a in range(ALPHAS.size):
        mw = None if gw is None else gw[mg][tp[a]]
        mc = np.bincount(inv[tp[a]], weights=mw, minlength=uniq.size).astype(np.float64)
        out[a] = np.sum(mc * (mc / np.maximum(1, gc[ug] + tc[up] - mc))) / np.maximum(1, n_tp[a])
    return out


def matches(fd: FrameData, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The per-frame HOTA matches of the unweighted evaluation: (GT rows, prediction rows, s)."""
    s = np.maximum(0.0, 1.0 - fd.d / radius)
    keep = s > 0
    gi, pj, s = fd.gi[keep], fd.pj[keep], s[keep]
    if gi.size == 0:
        return gi, pj, s
    return _matches(fd, gi, pj, _alignment(fd, gi, pj, s) * s, s)


def _weighted(fd: FrameData, radius: float, w: np.ndarray, fixed=None) -> dict:
    """:func:`hota` of the frame multiset in which frame t appears ``w[t]`` times: TrackEval's
    sums over frames become weighted sums; frames of weight 0 are left out of the solves.
    ``fixed``: the unweighted evaluation's :func:`matches`, kept instead of re-solving each
    frame (the bootstrap's fast approximation)."""
    gw, pw = w[fd.g_fi], w[fd.p_fi]
    n_gt, n_pr = float(gw.sum()), float(pw.sum())
    k = ALPHAS.size
    if n_pr == 0 or n_gt == 0:
        zero = np.zeros(k)
        return {"HOTA": 0.0, "DetA": 0.0, "AssA": 0.0, "LocA": 1.0, "HOTA_a": zero, "DetA_a": zero,
                "AssA_a": zero, "LocA_a": np.ones(k), "TP_a": zero, "FN_a": zero + n_gt, "FP_a": zero + n_pr}
    if fixed is None:
        s = np.maximum(0.0, 1.0 - fd.d / radius)
        keep = (s > 0) & (gw[fd.gi] > 0)
        gi, pj, s = fd.gi[keep], fd.pj[keep], s[keep]
        score = _alignment(fd, gi, pj, s, gw, pw) * s
        mg, mp, ms = _matches(fd, gi, pj, score, s)
    else:
        mg, mp, ms = fixed
    tp = (ms[None, :] >= ALPHAS[:, None] - _EPS)
    mw = gw[mg]
    n_tp = (tp * mw[None, :]).sum(1)
    fn, fp = n_gt - n_tp, n_pr - n_tp
    loca = np.maximum(1e-10, (tp * (ms * mw)[None, :]).sum(1)) / np.maximum(1e-10, n_tp)
    assa = _association(fd, mg, mp, tp, n_tp, gw, pw)
    deta = n_tp / np.maximum(1, n_tp + fn + fp)
    h = np.sqrt(deta * assa)
    return {"HOTA": float(h.mean()), "DetA": float(deta.mean()), "AssA": float(assa.mean()),
            "LocA": float(loca.mean()), "HOTA_a": h, "DetA_a": deta, "AssA_a": assa, "LocA_a": loca,
            "TP_a": n_tp, "FN_a": fn, "FP_a": fp}


def from_sums(tp, fn, fp, assa_tp, loca_tp) -> dict:
    """HOTA, DetA, AssA, LocA (means over α) and the per-α arrays from per-α sums over sequences
    (the last axis is α; leading axes, e.g. bootstrap resamples, are kept): TrackEval's
    ``HOTA.combine_sequences``: DetA = TP / max(1, TP + FN + FP), AssA = Σ AssA·TP / max(1, TP),
    LocA = max(1e-10, Σ LocA·TP) / max(1e-10, TP), HOTA = sqrt(DetA · AssA)."""
    tp, fn, fp = (np.asarray(v, np.float64) for v in (tp, fn, fp))
    assa = np.asarray(assa_tp, np.float64) / np.maximum(1.0, tp)
    loca = np.maximum(1e-10, np.asarray(loca_tp, np.float64)) / np.maximum(1e-10, tp)
    deta = tp / np.maximum(1.0, tp + fn + fp)
    h = np.sqrt(deta * assa)
    return {"HOTA": h.mean(-1), "DetA": deta.mean(-1), "AssA": assa.mean(-1), "LocA": loca.mean(-1),
            "HOTA_a": h, "DetA_a": deta, "AssA_a": assa, "LocA_a": loca, "TP_a": tp, "FN_a": fn, "FP_a": fp}


def combine(parts: list[dict]) -> dict:
    """:func:`from_sums` of several sequences' :func:`hota` results (their per-α arrays)."""
    if not parts:
        return from_sums(*(np.zeros(ALPHAS.size) for _ in range(5)))
    tot = {k: sum(np.asarray(p[k], np.float64) for p in parts) for k in ("TP_a", "FN_a", "FP_a")}
    return from_sums(tot["TP_a"], tot["FN_a"], tot["FP_a"], sum(p["AssA_a"] * p["TP_a"] for p in parts),
                     sum(p["LocA_a"] * p["TP_a"] for p in parts))
