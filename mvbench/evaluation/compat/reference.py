"""Exact re-implementations of the two reference evaluators everybody copies (hou-yz/MVDet).

Written from the behaviour documented in notes/eval-conventions.md and docs/eval.md, not from
their code. Both work in grid cells (2.5 cm; threshold ``td = 20`` cells = 0.5 m) on rows in
file order, because their tie-breaking depends on that order.

- :func:`pyeval_frames`: ``pyeval/evaluateDetection.py`` + ``CLEAR_MOD_HUN.py``. Only frames that
  have predictions; those after the last such frame that has GT are dropped (a predicted frame
  without GT before it is all false positives); distances > td are set to 1e6, scipy's
  ``linear_sum_assignment`` is solved and pairs with cost < td kept (so a pair at exactly td is
  not a match, but still took part in the assignment).
- :func:`matlab_frames`: ``evaluateDetection.m`` + ``CLEAR_MOD_HUN.m`` + ``Hungarian.m``. Only
  frames that have predictions, all of them (one without GT is all false positives); distances
  > td are Inf; ``Hungarian.m`` condenses the matrix, pads it with ``cnum`` extra rows/columns of
  cost ``Pmax`` (``cnum`` from a greedy, order-dependent starring) and returns every real pair of
  the optimal padded assignment, so a pair at exactly td is a match and the matching can be
  smaller than the maximum. Reproduced exactly: a frame whose greedy starring is maximum is
  solved by scipy's algorithm on the same padded matrix (all optima then give the same counts
  and distance sum); any other frame is solved by :func:`munkres`, a step-by-step Munkres with
  the same scan order and arithmetic as Hungarian.m.

Speed: both first take, for all frames at once, the matchings that are certain (unique optimum:
:mod:`mvbench.evaluation.compat.batch`); only the frames where ties or Hungarian.m's padding
decide are solved one by one, with :mod:`mvbench.evaluation.matching.lsap` (scipy's
``linear_sum_assignment`` restated step for step, so scipy is never imported) or :func:`munkres`.
The results are identical to solving every frame (``tests/test_eval_compat_fast.py``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mvbench.evaluation.compat.batch import certain_pairs, segment_sums
from mvbench.evaluation.matching.lsap import linear_sum_assignment

#: The references' threshold in 2.5 cm cells: 50 cm / 2.5 cm.
TD_CELLS = 50 / 2.5
#: pyeval replaces distances above td by this constant before linear_sum_assignment.
PYEVAL_BIG = 1e6


@dataclass
class CompatFrames:
    """Per-frame outcome of a reference evaluator (distances in cells)."""

    frames: np.ndarray          # frame numbers scored, sorted
    n_gt: np.ndarray
    n_pred: np.ndarray
    tp: np.ndarray
    sim: np.ndarray             # per frame sum over matches of (1 - d/td), only d < td
    gt_idx: np.ndarray          # matched pairs (row numbers into the inputs) ...
    pred_idx: np.ndarray
    dist: np.ndarray            # ... and their distances in cells
    notes: list[str] = field(default_factory=list)
    crashed: bool = False       # the original raises an exception on this input


def _groups(frames: np.ndarray, keys: np.ndarray) -> list[np.ndarray]:
    """Row indices (in file order) of ``frames == k`` for each k in ``keys``."""
    order = np.argsort(frames, kind="stable")
    sf = frames[order]
    lo = np.searchsorted(sf, keys, "left")
    hi = np.searchsorted(sf, keys, "right")
    return [order[a:b] for a, b in zip(lo, hi)]


def _dist(g: np.ndarray, p: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore", invalid="ignore"):     # 1e300-sized coordinates: distance inf
        dx = g[:, None, 0] - p[None, :, 0]
        dy = g[:, None, 1] - p[None, :, 1]
        return np.sqrt(dx * dx + dy * dy)


def _frame_index(keys: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of every row's frame in ``keys`` (sorted) and whether it is there."""
    fi = np.searchsorted(keys, f)
    return fi, keys[np.minimum(fi, keys.size - 1)] == f


def _empty(notes, crashed) -> CompatFrames:
    z = np.zeros(0, np.int64)
    return CompatFrames(z, z, z, z, np.zeros(0), z, z, np.zeros(0), notes, crashed)


def pyeval_frames(gt_f, gt_c, pr_f, pr_c, td: float = TD_CELLS, *, single_line: bool = False,
                  gt_single_line: bool = False) -> CompatFrames:
    """MVDet's Python evaluator, frame by frame (cells in, cells out)."""
    notes: list[str] = []
    crashed = False
    if single_line or gt_single_line:
        crashed = True
        notes.append("pyeval crashes on a one-line file (np.loadtxt returns a 1-D array and "
                     "'[:, 0]' raises IndexError); mvbench scores the line as a 1-row table")
    if pr_f.size == 0:
        notes.append("pyeval returns 0 for every metric when the prediction file is empty")
        return _empty(notes, crashed)
    keys = np.unique(pr_f)
    gfi, gin = _frame_index(keys, gt_f)
    pfi = np.searchsorted(keys, pr_f)
    n_gt = np.bincount(gfi[gin], minlength=keys.size)
    n_pr = np.bincount(pfi, minlength=keys.size)
    if not (n_gt > 0).any():
        notes.append("pyeval crashes when no prediction frame has GT (max() of an empty array); "
                     "mvbench reports what its formulas give after its clamping: 0")
        return _empty(notes, True)
    n = int(np.flatnonzero(n_gt > 0)[-1]) + 1
    if n < keys.size:
        notes.append(f"pyeval ignores {int(n_pr[n:].sum())} prediction(s) in {keys.size - n} frame(s) after the last "
                     f"prediction frame that has GT ({', '.join(map(str, keys[n:n + 5].tolist()))}"
                     f"{', ...' if keys.size - n > 5 else ''})")
    n_gt, n_pr = n_gt[:n], n_pr[:n]
    gidx = np.flatnonzero(gin & (gfi < n))
    pidx = np.flatnonzero(pfi < n)
    # 1e6 stands for "no pair" only while no frame's real distances can add up to it
    hard = (np.minimum(n_gt, n_pr) * td >= PYEVAL_BIG) | (td >= PYEVAL_BIG)
    cp = certain_pairs(gfi[gidx], gt_c[gidx], pfi[pidx], pr_c[pidx], td, hard, matlab=False)
    kept = cp.dist < td
    parts = [(gidx[cp.gt[kept]], pidx[cp.pred[kept]], cp.dist[kept], cp.frame[kept])]
    hf = np.flatnonzero(cp.hard)
    for t, gi, pi in zip(hf.tolist(), _groups(gt_f, keys[hf]), _groups(pr_f, keys[hf])):
        dist = _dist(gt_c[gi], pr_c[pi])
        cost = dist.copy()
        cost[cost > td] = PYEVAL_BIG
        r, c = linear_sum_assignment(cost)
        ok = cost[r, c] < td
        r, c = r[ok], c[ok]
        parts.append((gi[r], pi[c], dist[r, c], np.full(r.size, t, np.int64)))
    mg, mp, md, mf = (np.concatenate(x) for x in zip(*parts))
    o = np.lexsort((mg, mf))                             # by frame, then GT row: linear_sum_assignment's order
    mg, mp, md, mf = mg[o], mp[o], md[o], mf[o]
    tp = np.bincount(mf, minlength=n)
    sim = segment_sums(1.0 - md / td, mf, n)
    return CompatFrames(keys[:n], n_gt, n_pr, tp, sim, mg, mp, md, notes, crashed)


def matlab_frames(gt_f, gt_c, pr_f, pr_c, td: float = TD_CELLS) -> CompatFrames:
    """MVDet's MATLAB devkit, frame by frame (cells in, cells out)."""
    notes: list[str] = []
    if pr_f.size == 0:
        notes.append("the MATLAB devkit cannot evaluate an empty result (its CLEAR_MOD_HUN gets "
                     "empty matrices); mvbench reports 0 as its NaN->0 rule would")
        return _empty(notes, False)
    keys = np.unique(pr_f)
    n = keys.size
    gfi, gin = _frame_index(keys, gt_f)
    pfi = np.searchsorted(keys, pr_f)
    n_gt = np.bincount(gfi[gin], minlength=n)
    n_pr = np.bincount(pfi, minlength=n)
    gidx = np.flatnonzero(gin)
    cp = certain_pairs(gfi[gidx], gt_c[gidx], pfi, pr_c, td, np.zeros(n, bool), matlab=True)
    parts = [(gidx[cp.gt], cp.pred, cp.dist, cp.frame)]
    slow = 0
    hf = np.flatnonzero(cp.hard)
    for t, gi, pi in zip(hf.tolist(), _groups(gt_f, keys[hf]), _groups(pr_f, keys[hf])):
        dist = _dist(gt_c[gi], pr_c[pi])
        r, c, used_slow = hungarian_m(np.where(dist > td, np.inf, dist))
        slow += used_slow
        parts.append((gi[r], pi[c], dist[r, c], np.full(r.size, t, np.int64)))
    mg, mp, md, mf = (np.concatenate(x) for x in zip(*parts))
    o = np.lexsort((mp, mf))                             # by frame, then prediction: MATLAB's find order
    mg, mp, md, mf = mg[o], mp[o], md[o], mf[o]
    tp = np.bincount(mf, minlength=n)
    below = md < td
    sim = segment_sums(1.0 - md[below] / td, mf[below], n)
    if slow:
        notes.append(f"{slow} frame(s) where Hungarian.m's greedy padding is not maximum were solved "
                     "by the exact Munkres port (the result depends on row order, as in MATLAB)")
    if n_gt.sum() == 0:
        notes.append("no prediction frame has GT: the MATLAB devkit gives MODA = -Inf")
    return CompatFrames(keys, n_gt, n_pr, tp, sim, mg, mp, md, notes, False)


# ---------------------------------------------------------------------------------------------
# Hungarian.m
# ---------------------------------------------------------------------------------------------
def _greedy_stars(edge: np.ndarray) -> np.ndarray:
    """Row-major greedy starring of zeros (``edge`` True = zero); returns the star mask."""
    n, m = edge.shape
    star = np.zeros((n, m), bool)
    col_used = np.zeros(m, bool)
    for i in range(n):
        cand = edge[i] & ~col_used
        if cand.any():
            j = int(np.argmax(cand))
            star[i, j] = True
            col_used[j] = True
    return star


def hungarian_m(perf: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Matching that ``Hungarian.m`` returns for cost matrix ``perf`` (Inf = no edge).

    Returns (rows, cols, used_munkres): the matched pairs sorted by column then row (MATLAB's
    ``find`` order), and 1 when the exact Munkres port was needed.
    """
    finite = np.isfinite(perf)
    if not finite.any():
        z = np.zeros(0, np.int64)
        return z, z, 0
    xc = np.flatnonzero(finite.any(axis=1))
    yc = np.flatnonzero(finite.any(axis=0))
    block = perf[np.ix_(xc, yc)]
    lx, ly = xc.size, yc.size
    p = max(lx, ly)
    edge = np.ones((p, p), bool)                       # zero padding is "connected"
    edge[:lx, :ly] = np.isfinite(block)
    stars = _greedy_stars(edge)
    cnum = p - int(stars.sum())
    size = p + cnum
    pmax = float(block[np.isfinite(block)].max())
    pmax = max(pmax, 0.0) if (lx < p or ly < p) else pmax
    cost = np.full((size, size), pmax)
    cost[:lx, :ly] = block
    greedy_real = int(stars[:lx, :ly].sum())
    maxcard = _max_cardinality(np.isfinite(block))
    if greedy_real == maxcard:
        # every perfect matching of the padded matrix then has maxcard real pairs, and every
        # optimum the same distance sum: any exact solver gives Hungarian.m's counts
        r, c = linear_sum_assignment(cost)
        used = 0
    else:
        mask = munkres(cost)
        r, c = np.nonzero(mask)
        used = 1
    keep = (r < lx) & (c < ly)
    r, c = xc[r[keep]], yc[c[keep]]
    o = np.lexsort((r, c))
    return r[o], c[o], used


def _max_cardinality(adj: np.ndarray) -> int:
    cost = (~adj).astype(np.float64)
    r, c = linear_sum_assignment(cost)
    return int((cost[r, c] == 0).sum())


def munkres(cost: np.ndarray) -> np.ndarray:
    """Square min-cost assignment by the Munkres steps exactly as Hungarian.m orders them.

    Same operations in the same order (row-minimum subtraction, row-major greedy starring,
    first uncovered zero in row-major order, alternating path, add-then-subtract of the minimum
    uncovered value), so ties are broken as MATLAB breaks them. Returns the star mask.
    """
    c = np.array(cost, dtype=np.float64)
    n = c.shape[0]
    c -= c.min(axis=1, keepdims=True)                             # step 1
    star = _greedy_stars(c == 0)                                  # step 2
    prime = np.zeros_like(star)
    r_cov = np.zeros(n, bool)
    while True:
        c_cov = star.any(axis=0)                                  # step 3
        if c_cov.sum() == n:
            return star
        while True:                                               # step 4
            z = (c == 0) & ~r_cov[:, None] & ~c_cov[None, :]
            if not z.any():                                       # step 6
                ur, uc = ~r_cov, ~c_cov
                minval = c[np.ix_(ur, uc)].min()
                c[r_cov, :] += minval
                c[:, uc] -= minval
                continue
            k = int(np.argmax(z.ravel()))
            row, col = divmod(k, n)
            prime[row, col] = True
            srow = np.flatnonzero(star[row])
            if srow.size:
                r_cov[row] = True
                c_cov[srow] = False
                continue
            break
        # step 5: alternating path from the uncovered primed zero
        path = [(row, col)]
        while True:
            rs = np.flatnonzero(star[:, path[-1][1]])
            if rs.size == 0:
                break
            path.append((int(rs[0]), path[-1][1]))
            cs = np.flatnonzero(prime[path[-1][0]])
            path.append((path[-1][0], int(cs[0])))
        for (i, j) in path:
            if star[i, j]:
                star[i, j] = False
            else:
                star[i, j] = True
        prime[:] = False
        r_cov[:] = False
