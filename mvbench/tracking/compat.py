"""``--compat motmetrics``: the numbers EarlyBird's and TrackTacular's ``evaluation/mot_bev.py``
print, reproduced without py-motmetrics.

Their protocol: only the frames that have GT are evaluated (predictions in other frames are
dropped); rows keep the file's order within a frame; positions are grid cells times the cell
size (0.025); a pair may match when its squared distance is <= 1 (a 1 m gate, whatever the
radius elsewhere); the Hungarian cost is the distance in metres and MOTP is the mean matched
distance in metres. The summary holds py-motmetrics' ``motchallenge_metrics`` (fractions, MOTP in
metres, counts); :func:`tracktacular_logged` applies the rescaling TrackTacular logs.
"""
from __future__ import annotations

import numpy as np

from mvbench.evaluation.files.frameset import distinct
from mvbench.evaluation.matching.strict import candidate_pairs
from mvbench.grid import GroundGrid
from mvbench.tracking.clear import clear_counts, clear_events
from mvbench.tracking.metrics import identity, prepare
from mvbench.tracking.tracks import track_table

#: py-motmetrics' ``motchallenge_metrics``, in its order.
MOTCHALLENGE_METRICS = ("idf1", "idp", "idr", "recall", "precision", "num_unique_objects", "mostly_tracked",
                        "partially_tracked", "mostly_lost", "num_false_positives", "num_misses",
                        "num_switches", "num_fragmentations", "mota", "motp", "num_transfer",
                        "num_ascend", "num_migrate")
#: Their gate: ``norm2squared_matrix(..., max_d2=1)`` on positions in metres.
MAX_D2 = 1.0


def _gate(grid: GroundGrid, scale: float):
    origin = np.asarray(grid.origin)

    def pairs(g_fi, g_xy, p_fi, p_xy):
        gi, pj, _ = candidate_pairs(g_fi, g_xy, p_fi, p_xy, np.sqrt(MAX_D2) * grid.cell / scale + 1e-6)
        g = (g_xy[gi] - origin) / grid.cell * scale          # the cells they read, times their scale
        p = (p_xy[pj] - origin) / grid.cell * scale
        d2 = ((g - p) ** 2).sum(-1)
        keep = d2 <= MAX_D2
        return gi[keep], pj[keep], np.sqrt(d2[keep])
    return pairs


def _q(a, b) -> float:
    """numpy's quiet division, as motmetrics divides: x / 0 is inf for x > 0, NaN for 0 / 0."""
    if b:
        return float(a) / float(b)
    return float("inf") if a > 0 else float("-inf") if a < 0 else float("nan")


def _partial(gt, pred, grid: GroundGrid, scale: float | None, frames) -> dict:
    """One accumulator's summary plus the totals py-motmetrics combines sequences with."""
    gt, pred = track_table(gt, keep_order=True), track_table(pred, keep_order=True)
    scale = grid.cell if scale is None else float(scale)
    if frames is None:
        frames = distinct(np.asarray(gt["frame"], np.int64))
    fd = prepare(gt, pred, 1.0, frames, keep_order=True, pairs=_gate(grid, scale))
    c = clear_counts(fd, clear_events(fd))
    ids = identity(fd)
    out = {**c, "idtp": ids["IDTP"], "idfp": ids["IDFP"], "idfn": ids["IDFN"],
           "motp": _q(c["dist_sum"], c["num_detections"])}
    return _finish(out)


def _finish(t: dict) -> dict:
    det, n_gt = t["num_detections"], t["num_objects"]
    t.update({"idf1": _q(2 * t["idtp"], n_gt + t["num_predictions"]), "idp": _q(t["idtp"], t["idtp"] + t["idfp"]),
              "idr": _q(t["idtp"], t["idtp"] + t["idfn"]), "recall": _q(det, n_gt),
              "precision": _q(det, det + t["num_false_positives"]),
              "mota": 1.0 - _q(t["num_misses"] + t["num_switches"] + t["num_false_positives"], n_gt)})
    return t


def _public(t: dict) -> dict:
    return {k: t[k] for k in MOTCHALLENGE_METRICS}


def mot_bev_compat(gt, pred, grid: GroundGrid, scale: float | None = None, frames=None) -> dict:
    """py-motmetrics' summary as ``mot_bev.py`` computes it (see the module docstring).

    ``gt``/``pred``: track tables in metres, rows in file order (``read_tracks(...,
    keep_order=True)``); ``scale``: metres per cell they multiply by (default ``grid.cell``);
    ``frames``: the frames fed to the accumulator (default: the GT's frames).
    """
    return _public(_partial(gt, pred, grid, scale, frames))


_SUMMED = ("num_unique_objects", "mostly_tracked", "partially_tracked", "mostly_lost", "num_false_positives",
           "num_misses", "num_switches", "num_fragmentations", "num_transfer", "num_ascend", "num_migrate",
           "num_detections", "num_objects", "num_predictions", "idtp", "idfp", "idfn")


def tracktacular_compat(gt_seqs: dict, pred_seqs: dict, grid: GroundGrid, scale: float | None = None) -> dict:
    """TrackTacular's ``mot_metrics``: one accumulator per GT sequence, each fed every frame that
    has GT in any sequence, and py-motmetrics' ``OVERALL`` row (counts summed, ratios recomputed
    from the sums, MOTP weighted by matches). ``*_seqs``: sequence -> track table (file order).
    Returns {sequence: summary, ..., "OVERALL": summary}."""
    frames = distinct(np.concatenate([np.asarray(g["frame"], np.int64) for g in gt_seqs.values()]
                                      or [np.zeros(0, np.int64)]))
    empty = track_table(next(iter(gt_seqs.values())), keep_order=True).take(slice(0, 0)) if gt_seqs else None
    parts = {s: _partial(g, pred_seqs.get(s, empty), grid, scale, frames) for s, g in sorted(gt_seqs.items())}
    tot = {k: sum(p[k] for p in parts.values()) for k in _SUMMED}
    motp = sum(p["motp"] * p["num_detections"] for p in parts.values())
    tot["motp"] = _q(motp, tot["num_detections"])
    out = {s: _public(p) for s, p in parts.items()}
    out["OVERALL"] = _public(_finish(tot))
    return out


def tracktacular_logged(summary: dict) -> dict:
    """The values TrackTacular logs as ``track/<key>``: a value >= 1 whose key does not start with
    'num' is divided by num_unique_objects; then values < 1 become percent; MOTP becomes 100 - it.
    (So MT/PT/ML turn into percentages of the GT ids, and a perfect 1.0 MOTA or IDF1 is divided
    too, exactly as their loop does.)"""
    out = {}
    for k, v in summary.items():
        if v >= 1 and k[:3] != "num":
            v = v / summary["num_unique_objects"]
        v = v * 100 if v < 1 else v
        out[k] = 100 - v if k == "motp" else v
    return out
