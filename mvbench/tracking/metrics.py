"""Tracking scores on the ground plane: CLEAR MOT (as py-motmetrics), identity (IDF1/IDP/IDR, as
py-motmetrics), HOTA (as TrackEval), and MODA/MODP of the same rows ignoring ids.

A GT row and a prediction of the same frame may match when their distance is <= radius
(metres; default 1.0 m, the field's tracking convention). Keys of :func:`track_metrics` are
stable: ratios in percent, ``MOTP_m`` in metres, ``MOTP = 100 (1 - MOTP_m / radius)``, counts
as ints. Undefined ratios (no GT, no prediction) are NaN, never a silent 0; MOTA and MODA are
-inf when there are false positives but no GT (as MODA in ``mvbench eval``; motmetrics agrees).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.frameset import distinct, union
from mvbench.evaluation.matching.strict import candidate_pairs, max_matching_min_cost
from mvbench.evaluation.metrics import TRACK_METRICS, tracking_metrics
from mvbench.tracking.clear import FrameData, clear_counts, clear_events, per_frame_counts
from mvbench.tracking.hota import hota
from mvbench.tracking.tracks import track_table

#: The field's tracking radius (EarlyBird, TrackTacular: a 1 m gate), metres.
DEFAULT_RADIUS = 1.0

#: the stable metric keys (the tracking entries of the metric table, mvbench.evaluation.metrics)
METRIC_KEYS = TRACK_METRICS


@dataclass
class TrackScore:
    """The metrics (stable keys), the totals they come from, and what was evaluated."""

    metrics: dict
    counts: dict
    radius: float
    frames: np.ndarray
    hota_alpha: dict = field(default_factory=dict)
    per_frame: dict = field(default_factory=dict)
    sums: dict = field(default_factory=dict)        # the float totals pooling needs: dist_sum, det_sim


def _cut(df, frames: np.ndarray, keep_order: bool):
    f = np.asarray(df["frame"], np.int64)
    fi = np.searchsorted(frames, f)
    ok = (fi < frames.size) & (frames[np.minimum(fi, frames.size - 1)] == f) if frames.size else f < -1
    ids = np.asarray(df["id"], np.int64)[ok]
    fi = fi[ok]
    xy = np.stack([np.asarray(df["x"], np.float64)[ok], np.asarray(df["y"], np.float64)[ok]], -1)
    step = np.diff(fi)
    if (step >= 0).all() and (keep_order or ((step > 0) | (np.diff(ids) > 0)).all()):
        return fi, ids, xy                      # already in order (track_table sorts)
    order = np.argsort(fi, kind="stable") if keep_order else np.lexsort((ids, fi))
    return fi[order], ids[order], xy[order]


def prepare(gt, pred, radius: float, frames=None, keep_order: bool = False, pairs=None) -> FrameData:
    """Cut GT and prediction tracks into the evaluated frames (default: every frame either has).

    ``pairs``: a function (g_fi, g_xy, p_fi, p_xy) -> (gi, pj, d) replacing the gate
    (the compatibility mode's own distance); default: distance <= radius.
    """
    if frames is None:
        frames = union(np.asarray(gt["frame"], np.int64), np.asarray(pred["frame"], np.int64))
    frames = distinct(np.asarray(frames, np.int64))
    g_fi, g_ids, g_xy = _cut(gt, frames, keep_order)
    p_fi, p_ids, p_xy = _cut(pred, frames, keep_order)
    gu, g_id = np.unique(g_ids, return_inverse=True)
    pu, p_id = np.unique(p_ids, return_inverse=True)
    if pairs is None:
        gi, pj, d = candidate_pairs(g_fi, g_xy, p_fi, p_xy, radius)
    else:
        gi, pj, d = pairs(g_fi, g_xy, p_fi, p_xy)
    o = np.lexsort((pj, gi))
    return FrameData(frames, g_fi, g_id.astype(np.int64), g_xy, p_fi, p_id.astype(np.int64), p_xy,
                     int(gu.size), int(pu.size), gi[o].astype(np.int64), pj[o].astype(np.int64), d[o])


def id_pairs(fd: FrameData) -> tuple[np.ndarray, np.ndarray]:
    """(unique GT id x prediction id codes of the gated pairs, each pair's index into them)."""
    return np.unique(fd.g_id[fd.gi] * fd.n_pid + fd.p_id[fd.pj], return_inverse=True)


def identity(fd: FrameData, weights=None, per_frame: bool = False, pairs=None):
    """IDTP/IDFP/IDFN from the global one-to-one id assignment maximising gated co-occurrences.

    ``weights``: how many times each evaluated frame counts (a bootstrap resample; the totals
    become weighted sums). ``per_frame``: instead, the IDTP of each frame (the pairs of the
    assignment found in it). ``pairs``: :func:`id_pairs` of ``fd``, when already computed."""
    fw = None if weights is None else np.asarray(weights, np.float64)[fd.g_fi]
    n_gt = fd.g_id.size if fw is None else float(fw.sum())
    n_pr = fd.p_id.size if weights is None else float(np.asarray(weights, np.float64)[fd.p_fi].sum())
    idtp, chosen = 0, np.zeros(0, np.int64)
    if fd.gi.size:
        uniq, inv = id_pairs(fd) if pairs is None else pairs
        cnt = np.bincount(inv, weights=None if fw is None else fw[fd.gi], minlength=uniq.size)
        if fw is None:
            cnt = cnt.astype(np.int64)
        g, p, cnt = _top_columns(uniq // fd.n_pid, uniq % fd.n_pid, cnt)
        a, b, won = _max_assignment(g, p, cnt)
        idtp = int(won.sum()) if fw is None else float(won.sum())
        chosen = a * fd.n_pid + b
    if per_frame:
        hit = np.isin(fd.g_id[fd.gi] * fd.n_pid + fd.p_id[fd.pj], chosen) if fd.gi.size else np.zeros(0, bool)
        return np.bincount(fd.g_fi[fd.gi[hit]], minlength=fd.frames.size)
    return {"IDTP": idtp, "IDFP": n_pr - idtp, "IDFN": n_gt - idtp}


def _max_assignment(g: np.ndarray, p: np.ndarray, w: np.ndarray):
    """The one-to-one GT id -> prediction id assignment of maximum total weight over the
    weighted id pairs (g[k], p[k], w[k] > 0): (GT ids, prediction ids, weights) of its pairs.

    Solved per connected component of the pair graph (ids that never share a gated pair cannot
    compete), so memory follows the largest component, not GT ids x prediction ids; a component
    of one pair is taken as it is, the others go through one dense solve each.
    """
    from mvbench.evaluation.matching.lsap import solve
    from mvbench.evaluation.matching.strict import connected_components

    rows, r = np.unique(g, return_inverse=True)
    cols, c = np.unique(p, return_inverse=True)
    comp = connected_components(r, c + rows.size, rows.size + cols.size)
    ec = comp[r]                                         # each pair's component
    size = np.bincount(ec)
    single = size[ec] == 1
    out = [(g[single], p[single], w[single])]
    multi = np.flatnonzero(~single)
    multi = multi[np.argsort(ec[multi], kind="stable")]
    for k in np.split(multi, np.flatnonzero(np.diff(ec[multi])) + 1) if multi.size else ():
        rr, ri = np.unique(r[k], return_inverse=True)
        cc, ci = np.unique(c[k], return_inverse=True)
        m = np.zeros((rr.size, cc.size))
        m[ri, ci] = w[k]
        a, b = solve(m, maximize=True)
        ok = m[a, b] > 0
        out.append((rows[rr[a[ok]]], cols[cc[b[ok]]], m[a[ok], b[ok]]))
    return tuple(np.concatenate(x) for x in zip(*out))


def _top_columns(g: np.ndarray, p: np.ndarray, w: np.ndarray):
    """Keep, for each GT id, its ``n`` heaviest prediction ids (``n`` = number of GT ids): a
    maximum-weight matching can always be found among them (a GT id matched elsewhere has a free
    one of its top ``n``), so the optimum is unchanged and the matrix stays ids x (<= ids^2)."""
    n = distinct(g).size
    order = np.lexsort((p, -w, g))                       # per GT id, heaviest first
    g, p, w = g[order], p[order], w[order]
    start = np.searchsorted(g, g, side="left")
    keep = np.arange(g.size) - start < n
    return g[keep], p[keep], w[keep]


def detection(fd: FrameData, radius: float) -> dict:
    """MODA/MODP counts of the same rows ignoring ids (mvbench's detection matching)."""
    m = max_matching_min_cost(fd.gi, fd.pj, fd.d)
    tp = len(m)
    return {"TP": tp, "FP": fd.p_id.size - tp, "FN": fd.g_id.size - tp,
            "sim": float(np.sum(1.0 - m.dist / radius))}


def _check_radius(radius) -> float:
    try:
        r = float(radius)
    except (TypeError, ValueError):
        raise UsageError(f"radius must be a number of metres, not {radius!r}") from None
    if not np.isfinite(r) or r <= 0:
        raise UsageError(f"radius must be a positive number of metres, not {radius!r}")
    return r


def score_tracks(gt, pred, radius: float = DEFAULT_RADIUS, frames=None) -> TrackScore:
    """Every tracking metric of ``pred`` against ``gt`` (track tables in metres)."""
    radius = _check_radius(radius)
    gt, pred = track_table(gt), track_table(pred)
    fd = prepare(gt, pred, radius, frames)
    ev = clear_events(fd)
    c = clear_counts(fd, ev)
    ids = identity(fd)
    h = hota(fd, radius)
    det = detection(fd, radius)
    m = tracking_metrics({**c, **ids, "det_TP": det["TP"], "det_FP": det["FP"], "det_FN": det["FN"],
                          "det_sim": det["sim"], "radius": radius,
                          **{"hota_" + k: h[k] for k in ("HOTA", "DetA", "AssA", "LocA")}})
    counts = {**{k: v for k, v in c.items() if k != "dist_sum"}, **ids, "det_TP": det["TP"],
              "det_FP": det["FP"], "det_FN": det["FN"], "frames": int(fd.frames.size)}
    alpha = {k: h[k].tolist() for k in ALPHA_KEYS}
    return TrackScore(m, counts, radius, fd.frames, alpha, per_frame_counts(fd, ev),
                      {"dist_sum": float(c["dist_sum"]), "det_sim": float(det["sim"])})


#: HOTA's per-α values a score keeps (the last three are what pooling sums)
ALPHA_KEYS = ("HOTA_a", "DetA_a", "AssA_a", "LocA_a", "TP_a", "FN_a", "FP_a")
#: the counts that pool by summing (every count of a score but the frame count, which also sums)
_SUMMED = ("num_objects", "num_predictions", "num_matches", "num_switches", "num_detections", "num_misses",
           "num_false_positives", "num_fragmentations", "mostly_tracked", "partially_tracked", "mostly_lost",
           "num_unique_objects", "num_transfer", "num_ascend", "num_migrate", "IDTP", "IDFP", "IDFN",
           "det_TP", "det_FP", "det_FN", "frames")


def combine_sequences(scores: list[TrackScore], radius: float) -> TrackScore:
    """One score of several sequences, as TrackEval's ``combine_sequences`` pools them: CLEAR's
    and identity's counts summed (MOTA, MOTP, IDF1 ... from the totals; MT/PT/ML, IDSW, Frag
    summed), MODA/MODP from the summed id-free counts, HOTA from the per-α sums of TP/FN/FP with
    AssA and LocA weighted by each sequence's TP (:func:`mvbench.tracking.hota.combine`). A
    sequence's ids are its own: the same id in two sequences is two tracks."""
    from mvbench.tracking.hota import combine

    counts = {k: int(sum(s.counts[k] for s in scores)) for k in _SUMMED}
    sums = {k: float(sum(s.sums[k] for s in scores)) for k in ("dist_sum", "det_sim")}
    h = combine([{k: np.asarray(s.hota_alpha[k], np.float64) for k in ALPHA_KEYS} for s in scores])
    m = tracking_metrics({**counts, **sums, "radius": radius,
                          **{"hota_" + k: h[k] for k in ("HOTA", "DetA", "AssA", "LocA")}})
    frames = np.concatenate([s.frames for s in scores]) if scores else np.zeros(0, np.int64)
    return TrackScore(m, counts, radius, frames, {k: h[k].tolist() for k in ALPHA_KEYS}, {}, sums)


def track_metrics(gt, pred, radius: float = DEFAULT_RADIUS, frames=None) -> dict:
    """The stable metric dict (see :data:`METRIC_KEYS`) of ``pred`` against ``gt``."""
    return score_tracks(gt, pred, radius, frames).metrics
