"""The reference evaluators' matchings of all frames at once, where they are certain.

pyeval's ``linear_sum_assignment`` (distances > td set to 1e6) and the devkit's ``Hungarian.m``
(when its greedy starring already is a maximum matching) both return, in every frame, a
maximum-cardinality matching of the pairs with d <= td of minimum total distance; where that
matching is unique, any exact solver returns it, so the frame needs no per-frame solve. Such a
matching splits over the connected components of the frame's candidate graph, and this module
finds it for all frames at once: a lone edge is a match; a component with one GT point or one
prediction takes its nearest pair; a component of at most 4 GT points and 4 predictions is
solved by enumerating the 24 assignments of its padded 4 x 4 matrix. A frame is left to the
reference solver (``hard``) when one of its components has two optima within ``tie_eps``
(ties decide which pairs match), is larger, or (matlab) when Hungarian.m's greedy starring
of a component is not maximum (then its padding changes the result: the Munkres port).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from mvbench.evaluation.matching.strict import dense_inverse, local_index, candidate_pairs, connected_components

#: the 24 assignments of a 4 x 4 matrix: row i -> column _PERMS[k, i]
_PERMS = np.array(list(itertools.permutations(range(4))), np.int64)
_SMALL = 4


@dataclass
class CertainPairs:
    """The matched pairs of every frame that is not ``hard`` (rows into the inputs, d in cells)."""

    hard: np.ndarray        # bool per frame index: the reference solver must run on this frame
    gt: np.ndarray
    pred: np.ndarray
    dist: np.ndarray
    frame: np.ndarray       # frame index of each pair


def tie_eps(td: float) -> float:
    """Two totals closer than this (cells) count as a tie: scipy's float path may order them either way."""
    return 1e-6 + 1e-9 * td


def certain_pairs(gt_fi, gc, pr_fi, pc, td: float, hard: np.ndarray, matlab: bool) -> CertainPairs:
    """Per frame index (``gt_fi`` / ``pr_fi`` index ``hard``), the reference matching where it is certain.

    ``hard`` comes in with the frames the caller already leaves to the reference solver.
    """
    hard = hard.copy()
    gi, pj, d = candidate_pairs(gt_fi, gc, pr_fi, pc, td)
    keep = d <= td
    gi, pj, d = gi[keep], pj[keep], d[keep]
    if gi.size == 0:
        z = np.zeros(0, np.int64)
        return CertainPairs(hard, z, z, np.zeros(0), z)
    lone = (np.bincount(gi)[gi] == 1) & (np.bincount(pj)[pj] == 1)
    chosen = [np.flatnonzero(lone)]
    rest = np.flatnonzero(~lone)
    if rest.size:
        chosen += _components(gi[rest], pj[rest], d[rest], gt_fi[gi[rest]], rest, td, hard, matlab)
    e = np.concatenate(chosen)
    e = e[~hard[gt_fi[gi[e]]]]
    return CertainPairs(hard, gi[e], pj[e], d[e], gt_fi[gi[e]])


def _components(gi, pj, d, fe, eid, td, hard, matlab) -> list[np.ndarray]:
    """Chosen edges (as ``eid``) of the components that are not lone edges; marks ``hard`` frames."""
    _, gl = dense_inverse(gi)
    _, pl = dense_inverse(pj)
    ng = int(gl.max()) + 1
    lab = connected_components(gl, pl + ng, ng + int(pl.max()) + 1)
    comp = lab[gl]
    gcount = np.bincount(lab[:ng])[comp]
    pcount = np.bincount(lab[ng:])[comp]
    eps = tie_eps(td)
    out = []
    star = (gcount == 1) | (pcount == 1)
    if star.any():
        e = np.flatnonzero(star)
        o = e[np.lexsort((e, d[e], comp[e]))]
        first = np.r_[True, comp[o[1:]] != comp[o[:-1]]]
        b = np.flatnonzero(first)                       # a star has >= 2 edges: b + 1 is its runner-up
        tie = d[o[b + 1]] - d[o[b]] <= eps
        hard[fe[o[b[tie]]]] = True
        out.append(eid[o[b]])
    small = ~star & (gcount <= _SMALL) & (pcount <= _SMALL)
    if small.any():
        out.append(_enumerated(np.flatnonzero(small), gl, pl, comp, d, fe, eid, eps, hard, matlab))
    big = ~star & ~small
    hard[fe[big]] = True
    return out


def _enumerated(e, gl, pl, comp, d, fe, eid, eps, hard, matlab) -> np.ndarray:
    """Components of at most 4 x 4: the best of the 24 assignments (max pairs, then min distance)."""
    ec = comp[e]
    _, k = np.unique(ec, return_inverse=True)
    k = k.reshape(-1)
    gloc, _ = local_index(ec, gl[e])
    ploc, _ = local_index(ec, pl[e])
    K = int(k.max()) + 1
    edge = np.full((K, _SMALL, _SMALL), -1, np.int64)
    edge[k, gloc, ploc] = np.arange(e.size)
    dist = np.zeros((K, _SMALL, _SMALL))
    dist[k, gloc, ploc] = d[e]
    rows = np.arange(_SMALL)
    pe = edge[:, rows[None, :], _PERMS]                  # (K, 24, 4) edge per row of each assignment
    has = pe >= 0
    cnt = has.sum(-1)
    tot = np.where(has, dist[:, rows[None, :], _PERMS], 0.0).sum(-1)
    bits = np.where(has, 1 << (rows[None, :] * _SMALL + _PERMS), 0).sum(-1)
    kmax = cnt.max(1)
    tot_best = np.where(cnt == kmax[:, None], tot, np.inf)
    best = tot_best.argmin(1)
    ar = np.arange(K)
    near = (cnt == kmax[:, None]) & (tot_best <= tot_best[ar, best][:, None] + eps)
    tie = (near & (bits != bits[ar, best][:, None])).any(1)
    if matlab:
        tie |= _greedy_count(edge >= 0) < kmax           # Hungarian.m pads: the Munkres port decides
    comp_frame = np.zeros(K, np.int64)
    comp_frame[k] = fe[e]
    hard[comp_frame[tie]] = True
    pick = pe[ar, best]                                   # (K, 4) local edge numbers, -1 = none
    pick = pick[pick >= 0]
    return eid[e[pick]]


def _greedy_count(adj: np.ndarray) -> np.ndarray:
    """Stars of Hungarian.m's row-major greedy starring on each (K, 4, 4) adjacency."""
    K = adj.shape[0]
    used = np.zeros((K, _SMALL), bool)
    n = np.zeros(K, np.int64)
    ar = np.arange(K)
    for i in range(_SMALL):
        cand = adj[:, i, :] & ~used
        ok = cand.any(1)
        j = cand.argmax(1)
        used[ar[ok], j[ok]] = True
        n += ok
    return n


def segment_sums(values: np.ndarray, seg: np.ndarray, n: int) -> np.ndarray:
    """``np.sum`` of each run of ``values`` with the same (sorted) ``seg``, bit for bit as one call
    per run would give (numpy's pairwise summation depends on the run's length: runs of equal
    length are summed together as rows)."""
    out = np.zeros(n)
    if values.size == 0:
        return out
    starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])
    lens = np.diff(np.r_[starts, values.size])
    for L in np.unique(lens).tolist():
        s = starts[lens == L]
        out[seg[s]] = values[s[:, None] + np.arange(L)].sum(axis=1)
    return out
