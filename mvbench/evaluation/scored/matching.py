"""Matching of scored predictions, as predictions are added in descending score order (metres).

Two questions; an edge whose GT and prediction have no other edge is a match in both.

- ``greedy_tp``: COCO-style greedy matching for AP. Each prediction in turn (score order)
  takes the nearest still-unmatched GT within the radius (ties: the GT that comes first).
  Predictions of different frames never compete, so round k handles the k-th prediction of
  every frame at once: the number of rounds is the largest prediction count of a frame.
- ``threshold_deltas``: strict mode's optimal matching (maximise matches, then minimise the
  total distance) of the predictions ranked 1..k, for every k, without re-solving from scratch.
  Adding one prediction v to an optimal matching M, the new optimum is M xor P for one
  alternating path P starting at v (any other part of the symmetric difference would already
  have improved M or the new optimum), so one Bellman-Ford search per added prediction gives
  it: an augmenting path (one more match, least extra distance) if any free GT is reachable,
  else the alternating path ending at a matched prediction that lowers the total distance the
  most, else no change. Connected components of the candidate graph never interact; they are
  padded into dense blocks of similar size and searched all at once, one round per prediction
  rank within the component; a block wider than ``DENSE_MAX_GT`` GTs (a crowded frame, where
  the dense search costs GT^3 per prediction) is solved component by component with
  Dijkstra's search instead (``mvbench.evaluation.matching.incremental``), with the same result.
"""
from __future__ import annotations

import numpy as np

from mvbench.evaluation.matching.incremental import EPS, solve_component
from mvbench.evaluation.matching.strict import connected_components

#: Components whose dense block would be wider than this many GTs are solved one by one with
#: Dijkstra's search (``mvbench.evaluation.matching.incremental``) instead of the dense Bellman-Ford.
DENSE_MAX_GT = 64


def score_order(score: np.ndarray) -> np.ndarray:
    """Indices of the predictions by descending score, ties in file order."""
    return np.argsort(-np.asarray(score, np.float64), kind="stable")


def _graph(gi: np.ndarray, pj: np.ndarray, rank: np.ndarray):
    """Component of each edge, and each edge's GT and prediction position inside its component.

    GT positions follow the GT index; prediction positions follow ``rank`` (score order).
    Returns (comp per edge, gloc, ploc, GT count and prediction count per component).
    """
    ug, gl = np.unique(gi, return_inverse=True)
    up, pl = np.unique(pj, return_inverse=True)
    ng = ug.size
    lab = connected_components(gl, pl + ng, ng + up.size)
    cg, cp = lab[:ng], lab[ng:]
    n_comp = int(lab.max()) + 1
    g_pos = position_in_group(cg, ug, n_comp)
    p_pos = position_in_group(cp, rank[up], n_comp)
    return (cg[gl], g_pos[gl], p_pos[pl], np.bincount(cg, minlength=n_comp),
            np.bincount(cp, minlength=n_comp))


def position_in_group(group: np.ndarray, key: np.ndarray, n_groups: int, key_order=None) -> np.ndarray:
    """Rank of each node by ``key`` among the nodes of its group (0-based; ties by index).
    ``key_order``: the nodes sorted by ``key``, ties by index, where the caller has it."""
    order = np.argsort(key, kind="stable") if key_order is None else key_order
    order = order[np.argsort(_narrow(group)[order], kind="stable")]      # by group, then key, then index
    start = np.r_[0, np.cumsum(np.bincount(group, minlength=n_groups))[:-1]]
    pos = np.empty(group.size, np.int64)
    pos[order] = np.arange(group.size) - start[group[order]]
    return pos


def _narrow(a: np.ndarray) -> np.ndarray:
    """Non-negative integers ``a`` as uint8 or uint16 where they fit: numpy's stable sort of
    those is a radix sort (linear), of wider integers a merge sort."""
    top = int(a.max(initial=0))
    return a.astype(np.uint8) if top < 1 << 8 else a.astype(np.uint16) if top < 1 << 16 else a


def _lone(gi: np.ndarray, pj: np.ndarray, n_pred: int) -> np.ndarray:
    """Edges whose GT and prediction have no other edge: components of their own, always a match."""
    deg_g = np.bincount(gi)
    deg_p = np.bincount(pj, minlength=n_pred)
    return (deg_g[gi] == 1) & (deg_p[pj] == 1)


def greedy_groups(pj: np.ndarray, frame_rank: np.ndarray) -> np.ndarray:
    """Edge order grouping the edges by round (``frame_rank`` of their prediction), then prediction
    (a prediction's edges in any order: :func:`greedy_tp` does not depend on it). Two stable
    sorts: by prediction (candidate pairs come in a few sorted runs, which the merge sort takes
    as they are), then by round (few rounds: a radix sort)."""
    order = np.argsort(pj, kind="stable")
    return order[np.argsort(_narrow(frame_rank[pj[order]]), kind="stable")]


def greedy_tp(gi: np.ndarray, pj: np.ndarray, d: np.ndarray, rank: np.ndarray,
              frame_rank: np.ndarray, grouped: bool = False) -> np.ndarray:
    """Per prediction: True when the greedy pass in score order matches it (see module doc).

    ``rank``: position in score order (one entry per prediction); ``frame_rank``: position in
    score order among the predictions of its frame. Round r handles the r-th prediction of
    every frame at once (they never compete): each takes, among its edges to still-free GT,
    the least distance, then the least GT index. ``grouped``: the edges are already in
    :func:`greedy_groups` order (or a subset of it).
    """
    n_pred = rank.size
    tp = np.zeros(n_pred, bool)
    if gi.size == 0:
        return tp
    if not grouped:
        order = greedy_groups(pj, frame_rank)
        gi, pj, d = gi[order], pj[order], d[order]
    ploc = frame_rank[pj]
    bounds = np.searchsorted(ploc, np.arange(int(ploc[-1]) + 2))
    taken = np.zeros(int(gi.max()) + 1, bool)
    for r in range(bounds.size - 1):
        lo, hi = bounds[r], bounds[r + 1]
        free = lo + np.flatnonzero(~taken[gi[lo:hi]])
        if free.size == 0:
            continue
        g, p, dist = gi[free], pj[free], d[free]
        start = np.flatnonzero(np.r_[True, p[1:] != p[:-1]])
        nearest = dist == np.repeat(np.minimum.reduceat(dist, start), np.diff(np.r_[start, p.size]))
        choice = np.minimum.reduceat(np.where(nearest, g, g.max() + 1), start)
        taken[choice] = True
        tp[p[start]] = True
    return tp


def threshold_deltas(gi: np.ndarray, pj: np.ndarray, d: np.ndarray, sim: np.ndarray,
                     rank: np.ndarray, n_pred: int, dense_max_gt: float = DENSE_MAX_GT
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Per prediction: the change in strict TP and in summed similarity when it is added.

    Predictions are added in ``rank`` order; summing the deltas of the predictions ranked
    1..k gives the strict optimum of those k predictions. ``sim`` is the per-edge similarity
    (1 - d / radius, clipped), ``d`` the distance that the matching minimises. Blocks wider
    than ``dense_max_gt`` GTs are solved component by component with the same result.
    """
    dtp = np.zeros(n_pred, np.int64)
    dsim = np.zeros(n_pred)
    if gi.size == 0:
        return dtp, dsim
    lone = _lone(gi, pj, n_pred)
    dtp[pj[lone]] = 1
    dsim[pj[lone]] = sim[lone]
    keep = ~lone
    gi, pj, d, sim = gi[keep], pj[keep], d[keep], sim[keep]
    if gi.size == 0:
        return dtp, dsim
    comp, gloc, ploc, n_g, n_p = _graph(gi, pj, rank)
    for members in _buckets(n_g, n_p):
        members = members[np.argsort(-n_p[members], kind="stable")]    # most predictions first
        slot = np.full(n_g.size, -1, np.int64)
        slot[members] = np.arange(members.size)
        e = np.flatnonzero(slot[comp] >= 0)
        shape = (members.size, int(n_g[members].max()), int(n_p[members].max()))
        if shape[1] > dense_max_gt:
            for c in members:
                ec = e[comp[e] == c]
                btp, bsim = solve_component(gloc[ec], ploc[ec], d[ec], sim[ec], int(n_g[c]), int(n_p[c]), shape[1])
                pid = np.full(int(n_p[c]), -1, np.int64)
                pid[ploc[ec]] = pj[ec]
                dtp[pid], dsim[pid] = btp, bsim
            continue
        D = np.full(shape, np.inf)
        S = np.zeros(shape)
        pid = np.full(shape[::2], -1, np.int64)
        D[slot[comp[e]], gloc[e], ploc[e]] = d[e]
        S[slot[comp[e]], gloc[e], ploc[e]] = sim[e]
        pid[slot[comp[e]], ploc[e]] = pj[e]
        btp, bsim = _solve_block(D, S, n_p[members])
        ok = pid >= 0
        dtp[pid[ok]] = btp[ok]
        dsim[pid[ok]] = bsim[ok]
    return dtp, dsim


def _buckets(n_g: np.ndarray, n_p: np.ndarray) -> list[np.ndarray]:
    """Components grouped by (GT count, prediction count) rounded up to powers of two."""
    key = _log2_ceil(n_g) * 64 + _log2_ceil(n_p)
    order = np.argsort(key, kind="stable")
    cuts = np.flatnonzero(np.diff(key[order])) + 1
    return np.split(order, cuts)


def _log2_ceil(n: np.ndarray) -> np.ndarray:
    return np.ceil(np.log2(np.maximum(n, 1))).astype(np.int64)


def _solve_block(D: np.ndarray, S: np.ndarray, n_p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Incremental strict matching of K padded components at once (``n_p`` sorted descending).

    D, S: (K, G, P) distances (inf: no edge) and similarities; column v is the prediction of
    rank v. Returns per (component, rank) the change of TP and of summed similarity.
    """
    K, G, P = D.shape
    mg = np.full((K, G), -1, np.int64)           # prediction matched to each GT, -1: none
    dtp = np.zeros((K, P), np.int64)
    dsim = np.zeros((K, P))
    total = np.zeros(K)
    for v in range(P):
        k = int(np.count_nonzero(n_p > v))         # the components that have a prediction v
        Dk, mk = D[:k], mg[:k]
        c, par, dm, matched = _shortest_alternating(Dk, mk, v)
        free = (mk < 0) & np.isfinite(c)
        aug = np.where(free, c, np.inf)
        alt = np.where(matched & np.isfinite(c), c - dm, np.inf)
        has_aug = np.isfinite(aug.min(1))
        gain = alt.min(1) < -EPS
        end = np.where(has_aug, aug.argmin(1), alt.argmin(1))
        change = np.flatnonzero(has_aug | gain)
        _apply_paths(mk, par, change, end[change], v)
        new_total = _matched_sum(S[:k], mk)
        dtp[:k, v] = has_aug
        dsim[:k, v] = new_total - total[:k]
        total[:k] = new_total
    return dtp, dsim


def _shortest_alternating(D: np.ndarray, mg: np.ndarray, v: int):
    """Bellman-Ford from prediction v: least (distance added - distance removed) to reach each GT.

    A path alternates new edges (prediction -> GT) and matched edges (GT -> its prediction).
    Returns the cost per GT (inf: unreachable), the previous GT on the path (-1: reached
    from v directly), the matched distance of each GT and which GTs are matched.
    """
    K, G, _ = D.shape
    matched = mg >= 0
    col = np.where(matched, mg, 0)
    dm = np.where(matched, np.take_along_axis(D, col[:, :, None], 2)[:, :, 0], 0.0)   # D[g, mg[g]]
    # step[k, a, b]: from GT a through its prediction mg[a] to GT b: D[b, mg[a]] - D[a, mg[a]]
    through = np.take_along_axis(D, np.broadcast_to(col[:, None, :], (K, G, G)), 2)
    step = np.where(matched[:, :, None], through.transpose(0, 2, 1) - dm[:, :, None], np.inf)
    c = D[:, :, v].copy()
    par = np.full((K, G), -1, np.int64)
    if matched.any():
        for _ in range(G):
            cand = c[:, :, None] + step
            best = cand.min(1)
            upd = best < c - EPS
            if not upd.any():
                break
            par = np.where(upd, cand.argmin(1), par)
            c = np.where(upd, best, c)
    return c, par, dm, matched


def _apply_paths(mg: np.ndarray, par: np.ndarray, comps: np.ndarray, end: np.ndarray, v: int) -> None:
    """Flip the alternating path ending at GT ``end`` in each component of ``comps`` (in place).

    Walking back from the end, each GT on the path takes the prediction it was reached from:
    v for the first GT, else the prediction the previous GT was matched to (read before it
    is reassigned, since the walk goes backwards). An end GT that was matched frees its
    prediction simply by being reassigned.
    """
    g = end.copy()
    k = comps.copy()
    for _ in range(mg.shape[1] + 1):
        if k.size == 0:
            return
        prev = par[k, g]
        came_from = np.where(prev >= 0, mg[k, np.maximum(prev, 0)], v)
        mg[k, g] = came_from
        keep = prev >= 0
        k, g = k[keep], prev[keep]
    raise AssertionError("alternating path longer than the component")   # pragma: no cover


def _matched_sum(S: np.ndarray, mg: np.ndarray) -> np.ndarray:
    """Sum over matched GTs of the matched edge's similarity, per component."""
    s = np.take_along_axis(S, np.maximum(mg, 0)[:, :, None], 2)[:, :, 0]
    return np.where(mg >= 0, s, 0.0).sum(1)
