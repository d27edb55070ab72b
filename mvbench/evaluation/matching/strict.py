"""One-to-one matching of predictions to ground truth on the ground plane, per frame, in metres.

``match_strict`` is mvbench's own definition: a pair may match when its distance is <= radius;
the assignment maximises the number of matches, then minimises their total distance. It is
vectorised over all frames: candidate pairs come from one k-d tree query, the bipartite graph
is split into connected components, components with a single GT or a single prediction are
solved in closed form (nearest pair) and only the rest go through a small Hungarian solve.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mvbench.evaluation.matching.buckets import OFFSETS, bucket_finder, bucket_keys
from mvbench.evaluation.matching.lsap import augment

N_OFFSETS = len(OFFSETS)

#: Distances up to radius + RADIUS_TOL (metres) count as "<= radius" (float noise of 2.5 cm grids).
RADIUS_TOL = 1e-9


@dataclass
class Matches:
    """Matched pairs as index arrays into the GT and prediction tables, with distances (metres)."""

    gt: np.ndarray
    pred: np.ndarray
    dist: np.ndarray

    @classmethod
    def empty(cls) -> "Matches":
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))

    def __len__(self) -> int:
        return int(self.gt.shape[0])

    @classmethod
    def concat(cls, parts: list["Matches"]) -> "Matches":
        parts = [p for p in parts if len(p)]
        if not parts:
            return cls.empty()
        return cls(np.concatenate([p.gt for p in parts]), np.concatenate([p.pred for p in parts]),
                   np.concatenate([p.dist for p in parts]))


def candidate_pairs(gt_fi: np.ndarray, gt_xy: np.ndarray, pr_fi: np.ndarray, pr_xy: np.ndarray,
                    radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All (gt, pred) pairs of the same frame index within ``radius`` (+ tolerance) metres.

    Spatial hashing (:mod:`mvbench.evaluation.matching.buckets`): GT points are bucketed by (frame, cell)
    with cells of 2 x radius; a prediction can only meet GT in the 2 x 2 buckets around the
    quadrant of its own cell it lies in. Linear in the input; one lookup per neighbour, on
    blocks of :data:`BLOCK` predictions (bounded temporaries; the pairs come in the same order).
    """
    z = np.zeros(0, np.int64)
    if gt_fi.size == 0 or pr_fi.size == 0:
        return z, z, np.zeros(0)
    r = radius + RADIUS_TOL
    gkey, query, n_keys, exact = bucket_keys(gt_fi, gt_xy, pr_fi, pr_xy, 2.0 * r)
    order = np.argsort(gkey, kind="stable")
    if order.size < 2 ** 31:
        order = order.astype(np.int32)              # half the memory; the pairs leave as int64
    skey = gkey[order]
    del gkey
    brk = np.ones(skey.size + 1, bool)
    np.not_equal(skey[1:], skey[:-1], out=brk[1:-1])
    ustart = np.flatnonzero(brk).astype(order.dtype)   # bucket b: order[ustart[b]:ustart[b + 1]]
    del brk
    ukey = skey[ustart[:-1]]
    del skey
    find = bucket_finder(ukey, n_keys, gt_fi.size + pr_fi.size)
    del ukey
    small = np.int32 if pr_fi.size < 2 ** 31 else np.int64
    parts = []
    for o in range(N_OFFSETS):
        for lo in range(0, pr_fi.size, BLOCK):
            pj, pos = find(query(o, slice(lo, lo + BLOCK)))
            pj += lo
            part = _bucket_pairs(pj.astype(small), pos, order, ustart, gt_xy, pr_xy, r)
            if part is not None:
                parts.append(part)
    del order, ustart, find, query                  # before the copies of the pairs
    if not parts:
        return z, z, np.zeros(0)
    gi, pj, d = (_concat_free(parts, i) for i in range(3))
    if not exact:                  # far-off cells may share a float key: each pair once
        _, first = np.unique(gi * np.int64(pr_fi.size) + pj, return_index=True)
        first.sort()
        gi, pj, d = gi[first], pj[first], d[first]
    return gi, pj, d


#: Predictions looked up at a time in :func:`candidate_pairs`.
BLOCK = 1 << 20


def _bucket_pairs(pj, pos, order, ustart, gt_xy, pr_xy, r):
    """(gt, pred, distance) of predictions ``pj`` with the GT of buckets ``pos``, within r."""
    a = ustart[pos].astype(np.int64)
    n = ustart[pos + 1] - a
    del pos
    tot = int(n.sum())
    if tot == 0:
        return None
    idx = np.arange(tot)
    a -= np.cumsum(n)
    a += n
    idx += np.repeat(a, n)
    del a
    gi = order[idx]
    del idx
    pj = np.repeat(pj, n)
    d = _distances(gt_xy, pr_xy, gi, pj)
    keep = np.flatnonzero(d <= r)
    return gi[keep], pj[keep], d[keep]


def _concat_free(parts: list, i: int) -> np.ndarray:
    """Concatenate field ``i`` of the parts, dropping each part's copy (peak: one field, not three)."""
    out = np.concatenate([p[i] for p in parts], dtype=np.float64 if i == 2 else np.int64)
    for j, p in enumerate(parts):
        parts[j] = p[:i] + (None,) + p[i + 1:]
    return out


def _distances(gt_xy, pr_xy, gi, pj) -> np.ndarray:
    """sqrt(dx * dx + dy * dy), in place (the same floats, a third of the temporaries)."""
    with np.errstate(over="ignore", invalid="ignore"):       # 1e300-sized coordinates: distance inf
        dx = gt_xy[gi, 0]
        dx -= pr_xy[pj, 0]
        dx *= dx
        dy = gt_xy[gi, 1]
        dy -= pr_xy[pj, 1]
        dy *= dy
        dx += dy
        del dy
        return np.sqrt(dx, out=dx)


def dense_inverse(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distinct values, position of each element among them), in O(n) for small ints >= 0."""
    present = np.zeros(int(idx.max()) + 1, bool)
    present[idx] = True
    rank = np.cumsum(present) - 1
    return np.flatnonzero(present), rank[idx]


def max_matching_min_cost(gi: np.ndarray, pj: np.ndarray, d: np.ndarray, overwrite: bool = False) -> Matches:
    """Maximum-cardinality, then minimum-total-distance matching on the given candidate edges.

    ``overwrite``: the result is written into the input arrays (views of them come back),
    sparing a copy of the matches; for callers that own the edges.
    """
    if gi.size == 0:
        return Matches.empty()
    # an edge whose GT and prediction have no other edge is a component of its own: a match
    lone = _once(gi)
    lone &= _once(pj)
    if lone.all():
        return Matches(gi, pj, d)
    rest = np.flatnonzero(~lone)
    m = _solve_components(gi[rest], pj[rest], d[rest])
    del rest
    n = int(np.count_nonzero(lone))
    return Matches(*(_lone_then(lone, n, a, b, overwrite) for a, b in ((gi, m.gt), (pj, m.pred), (d, m.dist))))


def _once(idx: np.ndarray) -> np.ndarray:
    """Whether each element's value (an int >= 0) occurs once in ``idx``."""
    counts = np.bincount(idx)
    return counts[idx] == 1


def _lone_then(lone: np.ndarray, n: int, a: np.ndarray, b: np.ndarray, overwrite: bool) -> np.ndarray:
    """a[lone] followed by b, written once (into ``a`` itself when ``overwrite``)."""
    if overwrite and a.dtype == np.result_type(a, b):
        a[:n] = a[lone]                 # n + len(b) <= len(a): b holds edges that are not lone
        a[n:n + b.size] = b
        return a[:n + b.size]
    out = np.empty(n + b.size, np.result_type(a, b))
    np.compress(lone, a, out=out[:n])
    out[n:] = b
    return out


def _solve_components(gi: np.ndarray, pj: np.ndarray, d: np.ndarray) -> Matches:
    """The general case: split into connected components and solve each."""
    ug, gl = np.unique(gi, return_inverse=True)
    up, pl = np.unique(pj, return_inverse=True)
    ng, npr = ug.size, up.size
    lab = connected_components(gl, pl + ng, ng + npr)
    comp = lab[gl]                                   # component of each edge
    g_count = np.bincount(lab[:ng], minlength=lab.max() + 1)
    p_count = np.bincount(lab[ng:], minlength=lab.max() + 1)
    simple = (g_count[comp] == 1) | (p_count[comp] == 1)

    parts = []
    # components with one GT or one prediction: the single best edge (nearest; ties -> first)
    if simple.any():
        e = np.flatnonzero(simple)
        order = e[np.lexsort((e, d[e], comp[e]))]
        first = np.ones(order.size, bool)
        first[1:] = comp[order[1:]] != comp[order[:-1]]
        best = order[first]
        parts.append(Matches(gi[best], pj[best], d[best]))
    # the rest: a Hungarian solve per component, with local indices precomputed for all edges
    e = np.flatnonzero(~simple)
    if e.size:
        ec = comp[e]
        gloc, gsize = local_index(ec, gl[e])
        ploc, psize = local_index(ec, pl[e])
        order = np.argsort(ec, kind="stable")
        e, ec, gloc, ploc, gsize, psize = e[order], ec[order], gloc[order], ploc[order], gsize[order], psize[order]
        starts = np.flatnonzero(np.r_[True, ec[1:] != ec[:-1]])
        ends = np.r_[starts[1:], e.size]
        de = d[e]
        out_r = []
        # 2 x 2 components (the common case) in closed form: a connected 2 x 2 component has
        # >= 3 edges, so a perfect matching exists; take the cheaper valid one
        two = (gsize[starts] == 2) & (psize[starts] == 2)
        if two.any():
            cid = np.repeat(np.cumsum(two) - 1, ends - starts)        # 2x2 component number per edge
            in2 = np.repeat(two, ends - starts)
            k = int(two.sum())
            cost = np.full((k, 2, 2), np.inf)
            edge = np.full((k, 2, 2), -1, np.int64)
            cost[cid[in2], gloc[in2], ploc[in2]] = de[in2]
            edge[cid[in2], gloc[in2], ploc[in2]] = np.flatnonzero(in2)
            first = cost[:, 0, 0] + cost[:, 1, 1] <= cost[:, 0, 1] + cost[:, 1, 0]
            pick = np.where(first[:, None], np.stack([edge[:, 0, 0], edge[:, 1, 1]], 1),
                            np.stack([edge[:, 0, 1], edge[:, 1, 0]], 1))
            out_r.append(pick.ravel())
        big = 2.0 * (max(gsize.max(), psize.max()) + 1) * (float(de.max()) + 1.0)
        for s0, s1 in zip(starts[~two].tolist(), ends[~two].tolist()):
            shape = (int(gsize[s0]), int(psize[s0]))
            cost = np.full(shape, big)
            edge = np.full(shape, -1, np.int64)
            gg, pp = gloc[s0:s1], ploc[s0:s1]
            cost[gg, pp] = de[s0:s1]
            edge[gg, pp] = np.arange(s0, s1)
            r, c = min_cost_assignment(cost)
            out_r.append(edge[r, c][cost[r, c] < big])
        out_r = np.concatenate(out_r) if out_r else np.zeros(0, np.int64)
        idx = e[np.asarray(out_r, dtype=np.int64)]
        parts.append(Matches(gi[idx], pj[idx], d[idx]))
    return Matches.concat(parts)


def connected_components(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """Component label (0..k-1) of each of ``n`` nodes of the undirected graph with edges a-b.

    Min-label propagation with pointer jumping; the components here are small, so it converges
    in a few vectorised passes (and avoids importing scipy.sparse).
    """
    lab = np.arange(n)
    while True:
        m = np.minimum(lab[a], lab[b])
        new = lab.copy()
        np.minimum.at(new, a, m)
        np.minimum.at(new, b, m)
        while True:                       # pointer jumping: follow labels to their roots
            nxt = new[new]
            if (nxt == new).all():
                break
            new = nxt
        if (new == lab).all():
            break
        lab = new
    return np.unique(lab, return_inverse=True)[1].reshape(-1)


def min_cost_assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost assignment of min(n, m) pairs for a small finite (n, m) cost matrix.

    Shortest augmenting paths with dual variables (the Jonker-Volgenant / Crouse scheme that
    scipy's linear_sum_assignment uses), vectorised over columns. Returns (rows, cols) sorted by
    row. Written here so that strict scoring does not import scipy.optimize (0.3-0.6 s).
    """
    c = np.asarray(cost, dtype=np.float64)
    tr = c.shape[0] > c.shape[1]
    if tr:
        c = c.T
    n, m = c.shape
    u = np.zeros(n)
    v = np.zeros(m)
    col4row = np.full(n, -1, np.int64)
    row4col = np.full(m, -1, np.int64)
    for cur in range(n):
        shortest = np.full(m, np.inf)
        path = np.full(m, -1, np.int64)
        sr = np.zeros(n, bool)
        sc = np.zeros(m, bool)
        i, min_val, sink = cur, 0.0, -1
        while sink < 0:
            sr[i] = True
            red = min_val + c[i] - u[i] - v
            better = ~sc & (red < shortest)
            path[better] = i
            shortest[better] = red[better]
            cand = np.where(sc, np.inf, shortest)
            lowest = cand.min()
            ties = np.flatnonzero(cand == lowest)
            free = ties[row4col[ties] < 0]
            j = int(free[0] if free.size else ties[0])
            min_val = float(lowest)
            sc[j] = True
            if row4col[j] < 0:
                sink = j
            else:
                i = int(row4col[j])
        augment(u, v, shortest, path, col4row, row4col, cur, sink, min_val, sr, sc)
    rows = np.arange(n)
    if tr:
        order = np.argsort(col4row)
        return col4row[order], rows[order]
    return rows, col4row


def local_index(comp: np.ndarray, node: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per edge: rank of its node among the distinct nodes of its component, and their count."""
    span = int(node.max()) + 1
    if (int(comp.max()) + 1) * span >= 2 ** 62:
        return _local_index_rows(comp, node)
    key, inv = np.unique(comp.astype(np.int64) * span + node, return_inverse=True)   # sorted (comp, node)
    kc = key // span
    first = np.r_[True, kc[1:] != kc[:-1]]
    start = np.maximum.accumulate(np.where(first, np.arange(len(key)), 0))
    rank = np.arange(len(key)) - start
    size = np.bincount(kc)
    return rank[inv.reshape(-1)], size[comp]


def _local_index_rows(comp: np.ndarray, node: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`local_index` on (comp, node) rows, for ranges whose combined key overflows."""
    key = np.unique(np.column_stack([comp, node]), axis=0)          # sorted distinct (comp, node)
    first = np.r_[True, key[1:, 0] != key[:-1, 0]]
    start = np.maximum.accumulate(np.where(first, np.arange(len(key)), 0))
    rank = np.arange(len(key)) - start
    size = np.bincount(key[:, 0].astype(np.int64))
    pos = np.searchsorted(key[:, 0] * (node.max() + 1) + key[:, 1], comp * (node.max() + 1) + node)
    return rank[pos], size[comp]


def match_strict(gt_fi, gt_xy, pr_fi, pr_xy, radius: float) -> Matches:
    """mvbench matching of all frames at once: distance <= radius, max matches, then min distance."""
    return max_matching_min_cost(*candidate_pairs(gt_fi, gt_xy, pr_fi, pr_xy, radius), overwrite=True)
