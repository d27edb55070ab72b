"""nuScenes detection AP (its devkit's ``detection_cvpr_2019`` rule) of scored ground-plane points.

EarlyBird logs this as ``detect/mAP_3D`` (docs/scored.md: in which unit, and how it differs
from mvbench's COCO-style AP). For one class, over the prepared inputs of :mod:`scored` (every
scored frame pooled, as the devkit pools its samples):

1. **Order.** The devkit lists the predictions frame by frame (frames ascending, file order
   inside a frame) and sorts the (score, list position) pairs in descending order: equal
   scores go to the later prediction first.
2. **Matching**, at each threshold t of :data:`THRESHOLDS`: each prediction in that order
   takes the nearest still-unmatched GT of its frame (equal distances: the GT that comes
   first) if that distance is < t (strictly); else it is a false positive. The distance is
   the devkit's ``numpy.linalg.norm`` of the 2-vector, whose last bit depends on the dot
   kernel OpenBLAS picks for the CPU (fused or plain rounding); :func:`devkit_distance` gives
   the double this machine's numpy gives (:func:`norm_rounding`).
3. **AP.** Precision TP_i / i and recall TP_i / N after every prediction, linearly
   interpolated (``numpy.interp``, 0 beyond the last recall) at the 101 recalls 0, 0.01, ...,
   1; the levels up to :data:`MIN_RECALL` are dropped, :data:`MIN_PRECISION` is subtracted
   (negative values count 0) and the mean is divided by 1 - MIN_PRECISION. No GT or no true
   positive: AP = 0. ``mAP`` is the mean over the thresholds. All in percent.
"""
from __future__ import annotations

import functools

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.matching.strict import candidate_pairs
from mvbench.evaluation.scored.ap import ScoredInput, prepare
from mvbench.evaluation.scored.matching import greedy_groups, greedy_tp, position_in_group

#: The devkit's centre-distance thresholds, in the unit the coordinates are given in (metres here).
THRESHOLDS = (0.5, 1.0, 2.0, 4.0)
#: ``detection_cvpr_2019``'s min_recall and min_precision.
MIN_RECALL = 0.1
MIN_PRECISION = 0.1
#: The recall levels the devkit interpolates precision at.
RECALLS = np.linspace(0.0, 1.0, 101)
#: The keys of the JSON block.
KEYS = (*(f"AP@{t:g}" for t in THRESHOLDS), "mAP")
#: Metres per unit for ``--nuscenes-unit``: the unit a method's coordinates reached the devkit in.
UNITS = {"m": 1.0, "cm": 0.01, "cells": 0.025}

_SPLIT = 134217729.0        # 2**27 + 1: Veltkamp's split of a double into two 26-bit halves


def unit_scale(unit: str) -> float:
    """Metres per devkit unit: 'm', 'cm' or 'cells' (2.5 cm grid cells)."""
    if unit not in UNITS:
        raise UsageError(f"bad nuScenes unit {unit!r}", hint="m, cm or cells: the unit the method's coordinates "
                         "reached the devkit in (docs/scored.md)")
    return UNITS[unit]


def _two_sum(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """s = fl(a + b) and its exact error: a + b = s + err."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


def _exact_square(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """p = fl(a * a) and its exact error (Dekker), for |a| far from overflow and underflow."""
    p = a * a
    c = _SPLIT * a
    hi = c - (c - a)
    lo = a - hi
    return p, ((hi * hi - p) + 2.0 * hi * lo) + lo * lo


def fused_distance(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """sqrt(fma(dy, dy, dx * dx)) exactly (one rounding of the sum), without an fma instruction.

    dx * dx rounded plus dy * dy exact is s + u + w (error-free sums); fl(s + u) is the
    correctly rounded result unless s + u lies exactly halfway between two doubles and w != 0
    (under 1 % of pairs have w != 0), where the sign of w picks the neighbour.
    """
    dx = np.asarray(dx, np.float64)
    dy = np.asarray(dy, np.float64)
    q, e = _exact_square(dy)
    s, t = _two_sum(dx * dx, q)
    u, w = _two_sum(t, e)
    r = s + u
    k = np.flatnonzero(w)
    if k.size:
        rk, z = _two_sum(s[k], u[k])
        nb = np.nextafter(rk, np.where(z > 0, np.inf, -np.inf))
        beyond = (z != 0) & (np.abs(z) * 2.0 == np.abs(nb - rk)) & (np.sign(w[k]) == np.sign(z))
        r[k] = np.where(beyond, nb, rk)
    return np.sqrt(r)


def plain_distance(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """sqrt(dx * dx + dy * dy), each product and the sum rounded."""
    dx = np.asarray(dx, np.float64)
    dy = np.asarray(dy, np.float64)
    return np.sqrt(dx * dx + dy * dy)


#: (dx, dy) in 2.5 cm steps (each ``k * 0.025``) whose two roundings differ: the probes of
#: :func:`norm_rounding`.
_PROBES = ((3, 1), (5, 2), (6, 2), (7, 3), (1, 4), (10, 4))


@functools.lru_cache(maxsize=None)
def norm_rounding() -> str:
    """How this machine's ``numpy.linalg.norm`` of a 2-vector rounds: 'fused' or 'plain'.

    The devkit's distance is ``numpy.linalg.norm``, i.e. sqrt of OpenBLAS's dot product of the
    2-vector, and which dot kernel OpenBLAS picks depends on the CPU: seen fused (one rounding
    of the sum, an fma) on one machine and plainly rounded on an AVX2 AMD EPYC. The two differ
    in the last bit of some distances, which decides a pair that lies exactly at a threshold
    (0.5 m between two 2.5 cm lattice points, say). mvbench asks its own numpy on a few probes
    and rounds as it does; 'other' (neither) falls back to ``numpy.linalg.norm`` pair by pair.
    """
    dx, dy = np.array(_PROBES).T * 0.025
    got = np.array([np.linalg.norm(np.array([x, y])) for x, y in zip(dx, dy)])
    for name, fn in (("fused", fused_distance), ("plain", plain_distance)):
        if np.array_equal(got, fn(dx, dy)):
            return name
    return "other"


def devkit_distance(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """The devkit's centre distance on this machine, bit for bit (:func:`norm_rounding`)."""
    mode = norm_rounding()
    if mode == "fused":
        return fused_distance(dx, dy)
    if mode == "plain":
        return plain_distance(dx, dy)
    v = np.stack([np.asarray(dx, np.float64), np.asarray(dy, np.float64)], axis=-1)
    return np.array([np.linalg.norm(r) for r in v.reshape(-1, 2)]).reshape(v.shape[:-1])


def devkit_order(inp: ScoredInput) -> np.ndarray:
    """Prediction indices in the devkit's order: descending (score, position in its frame-by-frame list)."""
    listed = np.argsort(inp.pr_fi, kind="stable")[::-1]     # the devkit's list (frame by frame), last first
    return listed[np.argsort(-inp.score[listed], kind="stable")]


def ap_from_matches(tp: np.ndarray, n_gt: int) -> float:
    """The devkit's AP (percent) of predictions in its order, from their TP flags."""
    if n_gt == 0 or not tp.any():
        return 0.0
    ctp = np.cumsum(tp).astype(np.float64)
    prec = ctp / np.arange(1, tp.size + 1, dtype=np.float64)
    rec = ctp / float(n_gt)
    p = np.interp(RECALLS, rec, prec, right=0)[round(100 * MIN_RECALL) + 1:] - MIN_PRECISION
    p[p < 0] = 0
    return 100.0 * float(np.mean(p)) / (1.0 - MIN_PRECISION)


def nuscenes_of(inp: ScoredInput, unit: float = 1.0, pairs=None) -> dict[str, float]:
    """AP at each of :data:`THRESHOLDS` (times ``unit`` metres) and their mean, percent (module
    doc); ``pairs``: the candidate (gi, pj, d) within the largest threshold, if already known
    (``scored.ap.pairs_by_radius``)."""
    ths = [t * unit for t in THRESHOLDS]
    ranked = inp.score[inp.order]
    if not (ranked[1:] == ranked[:-1]).any():      # no equal scores: the devkit's order is mvbench's
        order, rank, frame_rank = inp.order, inp.rank, inp.frame_rank
    else:
        order = devkit_order(inp)
        rank = np.empty(order.size, np.int64)
        rank[order] = np.arange(order.size)
        frame_rank = position_in_group(inp.pr_fi, rank, inp.frames.size, order)
    gi, pj, d = pairs if pairs is not None else candidate_pairs(inp.gt_fi, inp.gt_xy, inp.pr_fi, inp.pr_xy,
                                                                max(ths))
    g = greedy_groups(pj, frame_rank)                    # one grouping serves every threshold
    gi, pj = gi[g], pj[g]
    if norm_rounding() == "plain":     # the candidates' sqrt(dx * dx + dy * dy): the devkit's, bit for bit
        d = d[g]
    else:
        d = devkit_distance(inp.pr_xy[pj, 0] - inp.gt_xy[gi, 0], inp.pr_xy[pj, 1] - inp.gt_xy[gi, 1])
    n_gt = int(inp.gt_fi.size)
    aps = {}
    for t, key in sorted(zip(ths, KEYS), reverse=True):    # each threshold's pairs lie within the last one's
        keep = np.flatnonzero(d < t)
        gi, pj, d = gi[keep], pj[keep], d[keep]
        aps[key] = ap_from_matches(greedy_tp(gi, pj, d, rank, frame_rank, grouped=True)[order], n_gt)
    out = {k: aps[k] for k in KEYS[:-1]}
    out["mAP"] = float(np.mean(list(out.values())))
    return out


def nuscenes_ap(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, frames=None, extra_frames: str = "error",
                unit: str = "m") -> dict[str, float]:
    """The devkit's AP@0.5/1/2/4 and mAP (percent) of ground-plane points in metres.

    ``unit``: the unit the thresholds are in ('m'; 'cm' or 'cells' reproduce a method that
    passed centimetres or 2.5 cm cells to the devkit); ``frames`` as in :func:`scored.prepare`.
    """
    inp = prepare(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, frames, extra_frames)
    return nuscenes_of(inp, unit_scale(unit))
