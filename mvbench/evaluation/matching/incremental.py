"""Strict matching of one large component, predictions added one by one (metres).

The same questions and answers as ``mvbench.evaluation.scored.matching._solve_block`` (adding prediction v to an
optimal matching M, the new optimum is M xor P for one alternating path P from v: the cheapest
augmenting path if a free GT is reachable, else the alternating path ending at a matched
prediction that lowers the total distance most, else no change), found with Dijkstra's search
on reduced costs instead of a dense Bellman-Ford. Every GT keeps a potential ``pg`` (and the
sink that every free GT leads to, ``pt``) such that, with a matched prediction's potential
pinned to ``pg[g] - d`` of its GT g, every edge costs ``d + pp[p] - pg[g] >= 0`` and every
free GT ``pg[g] - pt >= 0``; after each change the potentials move by the search's distances
(capped at the target's), which keeps those inequalities. The search stops as soon as the
cheapest free GT is settled, so it visits only the neighbourhood that the new prediction can
change; when every GT that an added prediction reaches is matched, no augmenting path exists
and the search for the best replacement stops once no unsettled GT can beat the best found.

A prediction left unmatched never gets matched later (no alternating path can enter it), and
a GT once matched stays matched, so neither needs tracking. The summed similarity is re-summed
over a zero-padded per-GT array of the dense block's width after each change, in GT order, so
that each prediction's change of similarity is the dense solver's to the bit.
"""
from __future__ import annotations

import numpy as np

#: Improvements below this many metres are float noise of equal-distance alternatives.
EPS = 1e-12


def solve_component(gl: np.ndarray, pl: np.ndarray, d: np.ndarray, s: np.ndarray,
                    n_g: int, n_p: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Per prediction (position ``pl`` = rank inside the component): change of TP and of summed
    similarity when it is added. ``gl``: GT position per edge; ``d``/``s``: distance/similarity;
    ``width``: the padded GT count that the similarity is summed over (>= ``n_g``)."""
    order = np.lexsort((gl, pl))
    gl, pl, d, s = gl[order], pl[order], d[order], s[order]
    start = np.searchsorted(pl, np.arange(n_p + 1))
    mg = np.full(n_g, -1, np.int64)          # prediction matched to each GT
    dm = np.zeros(n_g)                       # distance of each GT's matched edge
    sm = np.zeros(width)                     # similarity of each GT's matched edge (0: free)
    pg, pt = np.zeros(n_g), 0.0
    live = np.zeros(n_g, bool)               # GTs adjacent to an added prediction
    dtp = np.zeros(n_p, np.int64)
    dsim = np.zeros(n_p)
    total = 0.0
    for v in range(n_p):
        edges = slice(start[v], start[v + 1])
        live[gl[edges]] = True
        step = _search(v, edges, gl, d, s, start, mg, dm, pg, pt, saturated=not (live & (mg < 0)).any())
        if step is None:
            continue
        end, target, dist, done, prev, prev_d, prev_s, augment = step
        pg += np.where(done, np.minimum(dist, target), target)
        pt += target
        _flip(mg, dm, sm, prev, prev_d, prev_s, end, v)
        new_total = sm.sum()
        dtp[v] = augment
        dsim[v] = new_total - total
        total = new_total
    return dtp, dsim


def _search(v, edges, gl, d, s, start, mg, dm, pg, pt, saturated: bool):
    """Dijkstra from prediction v on reduced costs; None when the matching does not change.

    Returns (end GT, the target's reduced distance, reduced distance per GT, settled GTs, the
    previous GT on each GT's path (-1: reached from v), the distance and similarity of the edge
    each GT was reached by, whether the path augments).
    """
    n_g = mg.size
    eg, ed = gl[edges], d[edges]
    pv = np.max(pg[eg] - ed)                 # v's potential: its cheapest edge costs 0
    dist = np.full(n_g, np.inf)
    dist[eg] = ed + pv - pg[eg]
    key = dist.copy()                        # dist of the unsettled GTs, inf once settled
    done = np.zeros(n_g, bool)
    prev = np.full(n_g, -1, np.int64)
    prev_d, prev_s = np.zeros(n_g), np.zeros(n_g)
    prev_d[eg], prev_s[eg] = ed, s[edges]
    exit_cost = pg - dm                      # a matched GT's prediction's potential
    best_aug, aug_end = np.inf, -1           # reduced distance to the free-GT sink
    best_alt, alt_end, alt_key = np.inf, -1, 0.0   # true change of the total distance
    floor = np.min(exit_cost[mg >= 0]) if saturated and (mg >= 0).any() else 0.0
    while True:
        g = int(np.argmin(key))
        k = key[g]
        if k == np.inf or k >= best_aug:
            break
        if saturated and k + floor - pv >= min(best_alt, -EPS):
            break                            # no unsettled GT can lead to a better replacement
        done[g], key[g] = True, np.inf
        u = mg[g]
        if u < 0:
            if k + pg[g] - pt < best_aug:
                best_aug, aug_end = k + pg[g] - pt, g
            continue
        if k + exit_cost[g] - pv < best_alt:     # free u: the path's change of total distance
            best_alt, alt_end, alt_key = k + exit_cost[g] - pv, g, k
        lo, hi = start[u], start[u + 1]
        nb = gl[lo:hi]
        cand = k + exit_cost[g] + d[lo:hi] - pg[nb]
        better = (cand < dist[nb]) & ~done[nb]
        nb = nb[better]
        dist[nb] = key[nb] = cand[better]
        prev[nb] = g
        prev_d[nb], prev_s[nb] = d[lo:hi][better], s[lo:hi][better]
    if aug_end >= 0:
        return aug_end, best_aug, dist, done, prev, prev_d, prev_s, True
    if best_alt < -EPS:
        return alt_end, alt_key, dist, done, prev, prev_d, prev_s, False
    return None


def _flip(mg, dm, sm, prev, prev_d, prev_s, end: int, v: int) -> None:
    """Flip the alternating path ending at GT ``end`` (each GT takes the prediction it was
    reached from: v for the first, else the previous GT's prediction, read before it moves)."""
    g = end
    for _ in range(mg.size + 1):
        p = prev[g]
        mg[g] = v if p < 0 else mg[p]
        dm[g], sm[g] = prev_d[g], prev_s[g]
        if p < 0:
            return
        g = p
    raise AssertionError("alternating path longer than the component")   # pragma: no cover
