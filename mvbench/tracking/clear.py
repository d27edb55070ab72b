"""CLEAR MOT events exactly as py-motmetrics' ``MOTAccumulator.update`` makes them.

Per frame: (1) a GT id whose last matched hypothesis is present and within the gate keeps it
(the first GT row in order wins a contested hypothesis); (2) the rest are assigned by a
minimum-cost solve over the gated pairs (the same matrix, the same large constant for
forbidden pairs and the same scipy solver as motmetrics, so ties resolve the same way); a pair
whose GT id was last matched to another hypothesis is an ID switch; (3) unmatched GT rows are
misses, unmatched predictions false positives. The frames are sequential by nature, but only
the solver changes what the next frames' step 1 reads: step 1 runs on many frames at once, up to
the next frame with a pair left for the solver, and only that frame's solve runs on its own.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mvbench.evaluation.files.frameset import distinct

MATCH, SWITCH, MISS = 0, 1, 2


@dataclass
class FrameData:
    """Two track tables cut into evaluated frames, with dense ids and gated candidate pairs.

    Rows are sorted by frame index; ``*_start[t]:*_start[t+1]`` are frame ``t``'s rows.
    ``gi, pj, d``: candidate pairs (GT row, prediction row, distance in metres), sorted by GT
    row then prediction row.
    """

    frames: np.ndarray
    g_fi: np.ndarray
    g_id: np.ndarray
    g_xy: np.ndarray
    p_fi: np.ndarray
    p_id: np.ndarray
    p_xy: np.ndarray
    n_gid: int
    n_pid: int
    gi: np.ndarray
    pj: np.ndarray
    d: np.ndarray

    @cached_property
    def g_start(self) -> np.ndarray:
        return np.searchsorted(self.g_fi, np.arange(self.frames.size + 1))

    @cached_property
    def p_start(self) -> np.ndarray:
        return np.searchsorted(self.p_fi, np.arange(self.frames.size + 1))

    @cached_property
    def c_start(self) -> np.ndarray:
        return np.searchsorted(self.gi, self.g_start)


@dataclass
class ClearEvents:
    """Per GT row: MATCH / SWITCH / MISS and the matched prediction row (-1) with its distance;
    per prediction row: matched or not; the extra event counts motmetrics reports."""

    status: np.ndarray
    match: np.ndarray
    dist: np.ndarray
    pred_matched: np.ndarray
    transfer: int = 0
    ascend: int = 0
    migrate: int = 0


def assign_gated(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost assignment where NaN/inf forbid a pair, as motmetrics solves it with scipy:
    forbidden pairs get a constant larger than any feasible total, so the number of allowed
    matches is maximised first; forbidden pairs are dropped from the answer."""
    from mvbench.evaluation.matching.lsap import solve

    valid = np.isfinite(cost)
    if valid.sum(0).max(initial=0) <= 1 and valid.sum(1).max(initial=0) <= 1:
        return np.nonzero(valid)                # disjoint pairs: every solver returns them all
    if valid.all():
        finite = cost
    elif not valid.any():
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    else:
        big = 2 * min(cost.shape) * (np.abs(cost[valid]).max() + 1) + 1
        finite = np.where(valid, cost, big)
    r, c = solve(finite)
    keep = valid[r, c]
    return r[keep], c[keep]


class _State:
    """What motmetrics remembers between frames, as arrays over dense ids."""

    def __init__(self, n_gid: int, n_pid: int):
        self.m = np.full(n_gid, -1, np.int64)            # GT id -> last matched hypothesis
        self.res_m = np.full(n_pid, -1, np.int64)        # hypothesis -> GT id of its last new match
        self.last_match = np.zeros(n_gid, bool)          # GT id matched at least once
        self.hyp_seen = np.zeros(n_pid, bool)            # hypothesis matched at least once


def clear_events(fd: FrameData) -> ClearEvents:
    """Run motmetrics' per-frame algorithm over all frames of ``fd``.

    Only a frame with a pair left after the carry forward changes the state the next frames'
    carry forward reads (``m``: the solver alone sets it), so the carry forward of the frames up
    to the next such frame is done at once (:func:`_window`, a window of frames at a time) and
    only that frame's solve runs on its own (:func:`_solve_frame`): the events of a
    frame-by-frame loop."""
    n_g, n_p = fd.g_id.size, fd.p_id.size
    ev = ClearEvents(np.full(n_g, MISS, np.int8), np.full(n_g, -1, np.int64), np.zeros(n_g),
                     np.zeros(n_p, bool))
    st = _State(fd.n_gid, fd.n_pid)
    ids = (fd.g_id[fd.gi], fd.p_id[fd.pj])
    t, width, n = 0, _WINDOW, fd.frames.size
    while t < n:
        u = min(t + width, n)
        carry, solve_at = _window(fd, st, ids, t, u)
        if solve_at == u:
            _carry(fd, ev, st, carry)
            t, width = u, min(2 * width, _MAX_WINDOW)
            continue
        _carry(fd, ev, st, carry[carry < fd.c_start[solve_at + 1]])
        _solve_frame(fd, ev, st, solve_at)
        t, width = solve_at + 1, _WINDOW
    return ev


#: frames :func:`clear_events` looks at first after a solve, doubling while none comes, up to the maximum
_WINDOW, _MAX_WINDOW = 16, 4096


def _window(fd: FrameData, st: _State, ids, t: int, u: int):
    """Step 1 of motmetrics' ``update`` for frames t .. u - 1 under the state as it is: (the pairs
    carried forward, the first of those frames with a pair left for the solver, or u). A GT id
    keeps its last matched hypothesis if gated to it; a contested hypothesis goes to the first
    GT row. ``ids``: each pair's dense GT and prediction id."""
    gi, pj, (oid, hid) = fd.gi, fd.pj, ids
    a, b = int(fd.c_start[t]), int(fd.c_start[u])
    carry = np.flatnonzero(st.m[oid[a:b]] == hid[a:b]) + a
    g0, p0 = int(fd.g_start[t]), int(fd.p_start[t])
    p_done = np.zeros(int(fd.p_start[u]) - p0, bool)
    p_done[pj[carry] - p0] = True
    if np.count_nonzero(p_done) < carry.size:           # a hypothesis carried by two GT rows
        _, first = np.unique(pj[carry], return_index=True)
        carry = carry[np.sort(first)]
    g_done = np.zeros(int(fd.g_start[u]) - g0, bool)
    g_done[gi[carry] - g0] = True
    left = np.flatnonzero(~g_done[gi[a:b] - g0] & ~p_done[pj[a:b] - p0])
    return carry, (int(fd.g_fi[gi[a + left[0]]]) if left.size else u)


def _carry(fd: FrameData, ev: ClearEvents, st: _State, carry: np.ndarray) -> None:
    """The matches of the pairs ``carry`` (indices into ``fd``'s pairs) carried forward."""
    g, p = fd.gi[carry], fd.pj[carry]
    ev.status[g] = MATCH
    ev.match[g] = p
    ev.dist[g] = fd.d[carry]
    ev.pred_matched[p] = True
    st.last_match[fd.g_id[g]] = True
    st.hyp_seen[fd.p_id[p]] = True


def _solve_frame(fd: FrameData, ev: ClearEvents, st: _State, t: int) -> None:
    """Step 2 of frame ``t``'s ``update``, after its carry forward: the pairs left go through the
    solver; a pair whose GT id was last matched to another hypothesis is a switch."""
    cs, ce = fd.c_start[t], fd.c_start[t + 1]
    gs, ge, ps, pe = int(fd.g_start[t]), int(fd.g_start[t + 1]), int(fd.p_start[t]), int(fd.p_start[t + 1])
    gi, pj, d = fd.gi[cs:ce], fd.pj[cs:ce], fd.d[cs:ce]
    free = (ev.match[gi] < 0) & ~ev.pred_matched[pj]
    cost = np.full((ge - gs, pe - ps), np.nan)
    cost[gi[free] - gs, pj[free] - ps] = d[free]
    r, c = assign_gated(cost)
    g, p = r + gs, c + ps
    o, h = fd.g_id[g], fd.p_id[p]
    switch = (st.m[o] >= 0) & (st.m[o] != h)
    transfer = (st.res_m[h] >= 0) & (st.res_m[h] != o)
    ev.ascend += int((switch & ~st.hyp_seen[h]).sum())
    ev.migrate += int((transfer & ~st.last_match[o]).sum())
    ev.transfer += int(transfer.sum())
    ev.status[g] = np.where(switch, SWITCH, MATCH)
    ev.match[g] = p
    ev.dist[g] = cost[r, c]
    ev.pred_matched[p] = True
    st.hyp_seen[h] = True
    st.last_match[o] = True
    st.m[o] = h
    st.res_m[h] = o


def clear_counts(fd: FrameData, ev: ClearEvents) -> dict:
    """CLEAR MOT totals by motmetrics' definitions (counts as ints, distances summed)."""
    matched = ev.status != MISS
    n_match = int((ev.status == MATCH).sum())
    n_switch = int((ev.status == SWITCH).sum())
    n_gt, n_pred = int(fd.g_id.size), int(fd.p_id.size)
    mt, pt, ml = _coverage(fd, matched)
    return {"num_objects": n_gt, "num_predictions": n_pred, "num_matches": n_match,
            "num_switches": n_switch, "num_detections": n_match + n_switch,
            "num_misses": n_gt - n_match - n_switch,
            "num_false_positives": int(n_pred - ev.pred_matched.sum()),
            "num_fragmentations": _fragmentations(fd, matched),
            "mostly_tracked": mt, "partially_tracked": pt, "mostly_lost": ml,
            "num_unique_objects": int(distinct(fd.g_id).size),
            "num_transfer": ev.transfer, "num_ascend": ev.ascend, "num_migrate": ev.migrate,
            "dist_sum": float(ev.dist[matched].sum())}


def _coverage(fd: FrameData, matched: np.ndarray) -> tuple[int, int, int]:
    """MT / PT / ML: GT ids matched in >= 80 %, 20..80 %, < 20 % of the frames they appear in."""
    if fd.g_id.size == 0:
        return 0, 0, 0
    present = np.bincount(fd.g_id, minlength=fd.n_gid)
    tracked = np.bincount(fd.g_id, weights=matched, minlength=fd.n_gid)
    ids = present > 0
    ratio = tracked[ids] / present[ids]
    mt = int((ratio >= 0.8).sum())
    ml = int((ratio < 0.2).sum())
    return mt, int(ids.sum()) - mt - ml, ml


def _fragmentations(fd: FrameData, matched: np.ndarray) -> int:
    """Times a GT id goes from tracked to missed between its first and last tracked frame."""
    if fd.g_id.size == 0:
        return 0
    order = np.lexsort((fd.g_fi, fd.g_id))
    oid, tr = fd.g_id[order], matched[order]
    pos = np.arange(oid.size)
    last = np.full(fd.n_gid, -1)
    np.maximum.at(last, oid[tr], pos[tr])
    same = np.r_[False, oid[1:] == oid[:-1]]
    prev_tr = np.r_[False, tr[:-1]]
    starts_gap = same & prev_tr & ~tr & (pos < last[oid])
    return int(starts_gap.sum())


def per_frame_counts(fd: FrameData, ev: ClearEvents) -> dict[str, np.ndarray]:
    """CLEAR MOT counts per evaluated frame (arrays aligned with ``fd.frames``): gt, pred,
    matches, switches, misses, false_positives, dist_sum (metres). They sum to the totals; the
    bootstrap over frames resamples them."""
    n = fd.frames.size
    st = ev.status
    out = {"frame": fd.frames.copy(), "gt": np.bincount(fd.g_fi, minlength=n),
           "pred": np.bincount(fd.p_fi, minlength=n),
           "matches": np.bincount(fd.g_fi[st == MATCH], minlength=n),
           "switches": np.bincount(fd.g_fi[st == SWITCH], minlength=n),
           "misses": np.bincount(fd.g_fi[st == MISS], minlength=n),
           "false_positives": np.bincount(fd.p_fi[~ev.pred_matched], minlength=n),
           "dist_sum": np.bincount(fd.g_fi[st != MISS], weights=ev.dist[st != MISS], minlength=n)}
    return out
