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
    """All (gt, pred) pairs of the same frame index within ``radius`` (+ tolerance) metres."""
    if gt_fi.size == 0 or pr_fi.size == 0:
        z = np.zeros(0, np.int64)
        return z, z, np.zeros(0)
    from scipy.spatial import cKDTree

    # frames become a third coordinate far enough apart that no pair crosses frames
    lo = min(gt_fi.min(), pr_fi.min())
    sep = 4.0 * radius + 1.0
    a = np.column_stack([gt_xy, (gt_fi - lo) * sep])
    b = np.column_stack([pr_xy, (pr_fi - lo) * sep])
    m = cKDTree(a).sparse_distance_matrix(cKDTree(b), radius + RADIUS_TOL, output_type="ndarray")
    gi = m["i"].astype(np.int64)
    pj = m["j"].astype(np.int64)
    # recompute in 2D so the distance does not depend on the frame coordinate's rounding
    d = np.hypot(gt_xy[gi, 0] - pr_xy[pj, 0], gt_xy[gi, 1] - pr_xy[pj, 1])
    keep = d <= radius + RADIUS_TOL
    return gi[keep], pj[keep], d[keep]


def max_matching_min_cost(gi: np.ndarray, pj: np.ndarray, d: np.ndarray) -> Matches:
    """Maximum-cardinality, then minimum-total-distance matching on the given candidate edges."""
    if gi.size == 0:
        return Matches.empty()
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    ug, gl = np.unique(gi, return_inverse=True)
    up, pl = np.unique(pj, return_inverse=True)
    ng, npr = ug.size, up.size
    n = ng + npr
    graph = coo_matrix((np.ones(gi.size, np.int8), (gl, pl + ng)), shape=(n, n))
    _, lab = connected_components(graph, directed=False)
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
    # the rest: a Hungarian solve per component
    e = np.flatnonzero(~simple)
    if e.size:
        from scipy.optimize import linear_sum_assignment

        order = e[np.argsort(comp[e], kind="stable")]
        cuts = np.flatnonzero(np.diff(comp[order])) + 1
        for grp in np.split(order, cuts):
            rg, ri = np.unique(gl[grp], return_inverse=True)
            cg, ci = np.unique(pl[grp], return_inverse=True)
            k = min(rg.size, cg.size)
            big = 2.0 * (k + 1) * (d[grp].max() + 1.0)   # any non-edge costs more than all edges
            cost = np.full((rg.size, cg.size), big)
            cost[ri, ci] = d[grp]
            r, c = linear_sum_assignment(cost)
            ok = cost[r, c] < big
            r, c = r[ok], c[ok]
            dd = cost[r, c]
            parts.append(Matches(ug[rg[r]], up[cg[c]], dd))
    return Matches.concat(parts)


def match_strict(gt_fi, gt_xy, pr_fi, pr_xy, radius: float) -> Matches:
    """mvbench matching of all frames at once: distance <= radius, max matches, then min distance."""
    gi, pj, d = candidate_pairs(gt_fi, gt_xy, pr_fi, pr_xy, radius)
    return max_matching_min_cost(gi, pj, d)
