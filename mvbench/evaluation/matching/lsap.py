"""``linear_sum_assignment`` as scipy computes it, step for step, without importing scipy.

MVDet's pyeval solves every frame with ``scipy.optimize.linear_sum_assignment`` (and mvbench's
matlab mode solves Hungarian.m's padded matrix the same way when every optimum gives the same
counts). Where several assignments have the same cost, which one scipy returns decides which
pairs match (and, in pyeval, whether a pair at exactly the threshold takes part), so the compat
modes need scipy's own choice; importing scipy.optimize, however, costs 0.3-1 s, more than
scoring a 5 000-frame file. This is a re-statement of the algorithm of scipy's
``rectangular_lsap.cpp`` (Crouse's shortest augmenting path) as scipy 1.10 to 1.17 ship it: the
same scan order of the remaining columns (filled in reverse, removed by moving the last one in),
the same tie-breaking (among the cheapest, the last free column, else the first), the same
arithmetic (``minVal + c - u_i - v_j`` left to right, on the costs as given) and the same output
order. (scipy's development branch now shifts the costs by their minimum first, which can
break float ties otherwise; the parity test says so if the installed scipy differs.) ``tests/test_eval_parity.py`` checks it against scipy on matrices full of ties.
"""
from __future__ import annotations

import functools
import time

import numpy as np


def linear_sum_assignment(cost) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of a minimum-cost assignment of min(n, m) pairs, exactly as scipy returns them.

    ``cost``: (n, m) finite or +inf (forbidden) floats. Raises ValueError when no complete
    assignment avoids the +inf entries (scipy: 'cost matrix is infeasible').
    """
    c = np.array(cost, dtype=np.float64)
    if c.ndim != 2:
        raise ValueError("expected a matrix")
    nr, nc = c.shape
    z = np.zeros(0, np.int64)
    if nr == 0 or nc == 0:
        return z, z
    transpose = nc < nr
    if transpose:
        c = np.ascontiguousarray(c.T)
        nr, nc = nc, nr
    if np.isnan(c).any() or (c == -np.inf).any():
        raise ValueError("matrix contains invalid numeric entries")
    col4row = _solve(c, nr, nc)
    if transpose:
        order = np.argsort(col4row, kind="stable")
        return col4row[order], order.astype(np.int64)
    return np.arange(nr, dtype=np.int64), col4row


#: the smaller side above which scipy's solver is worth the import of scipy.optimize (0.3-1 s)
#: when its compiled module cannot be loaded on its own (:func:`compiled`); below it this
#: module's restatement answers in less time than the import takes
SCIPY_ABOVE = 64
#: ... and the seconds of restatement after which the process imports scipy.optimize for the
#: rest of its small matrices too (a bootstrap solves 10^5 of them: about 1 ms each in Python)
SCIPY_AFTER_S = 0.5

_spent = [0.0]          # seconds this process has spent in the restatement through solve()


@functools.lru_cache(maxsize=None)
def compiled():
    """scipy's compiled ``linear_sum_assignment`` (the very function ``scipy.optimize`` exports,
    from its ``_lsap`` extension module), loaded without importing the ``scipy.optimize`` package,
    whose import costs 0.3-1 s of a 1 s command; None where that module is not found or does not
    answer a 2 x 2 check (scipy's layout changed), and :func:`solve` falls back."""
    import importlib.machinery
    import importlib.util
    import os

    try:
        spec = importlib.util.find_spec("scipy")
        folder = os.path.join(spec.submodule_search_locations[0], "optimize")
        name = next(f for f in sorted(os.listdir(folder)) if f.startswith("_lsap.")
                    and f.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES)))
        path = os.path.join(folder, name)
        loader = importlib.machinery.ExtensionFileLoader("scipy.optimize._lsap", path)
        module = importlib.util.module_from_spec(importlib.util.spec_from_file_location(
            "scipy.optimize._lsap", path, loader=loader))
        loader.exec_module(module)
        fn = module.linear_sum_assignment
        r, c = fn(np.array([[2.0, 1.0], [1.0, 3.0]]), maximize=False)
        if r.tolist() != [0, 1] or c.tolist() != [1, 0]:
            return None
        return fn
    except Exception:         # noqa: BLE001 - any failure: the public import instead
        return None


def solve(cost, maximize: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.optimize.linear_sum_assignment(cost, maximize)``'s answer, the same pairs in the same
    order: scipy's compiled solver itself (:func:`compiled`), or where it cannot be loaded on its
    own, this module's restatement for small matrices until it has cost :data:`SCIPY_AFTER_S`
    and the public ``scipy.optimize`` import above that. All give the same answer."""
    c = np.asarray(cost, dtype=np.float64)
    fn = compiled()
    if fn is not None:
        return fn(c, maximize=maximize)
    if c.ndim == 2 and (min(c.shape) > SCIPY_ABOVE or _spent[0] > SCIPY_AFTER_S):
        from scipy.optimize import linear_sum_assignment as scipy_lsap
        return scipy_lsap(c, maximize=maximize)
    t = time.perf_counter()
    try:
        return linear_sum_assignment(-c if maximize else c)
    finally:
        _spent[0] += time.perf_counter() - t


def _solve(c: np.ndarray, nr: int, nc: int) -> np.ndarray:
    u = np.zeros(nr)
    v = np.zeros(nc)
    sp = np.empty(nc)
    path = np.full(nc, -1, np.int64)
    col4row = np.full(nr, -1, np.int64)
    row4col = np.full(nc, -1, np.int64)
    for cur in range(nr):
        sink, min_val, sr, sc = _augmenting_path(c, u, v, sp, path, row4col, cur, nc)
        augment(u, v, sp, path, col4row, row4col, cur, sink, min_val, sr, sc)
    return col4row


def augment(u, v, shortest, path, col4row, row4col, cur, sink, min_val, sr, sc) -> None:
    """After a shortest augmenting path from row ``cur`` to column ``sink``: update the dual
    variables and flip the path into the assignment (in place; Crouse's step, shared with
    :func:`mvbench.evaluation.matching.strict.min_cost_assignment`)."""
    u[cur] += min_val
    others = sr.copy()
    others[cur] = False
    u[others] += min_val - shortest[col4row[others]]
    v[sc] -= min_val - shortest[sc]
    j = sink
    while True:
        i = int(path[j])
        row4col[j] = i
        col4row[i], j = j, int(col4row[i])
        if i == cur:
            break


def _augmenting_path(c, u, v, sp, path, row4col, i: int, nc: int):
    """The shortest augmenting path from row ``i``: (sink column, its cost, rows seen, columns seen)."""
    remaining = np.arange(nc - 1, -1, -1, dtype=np.int64)
    num = nc
    sr = np.zeros(c.shape[0], bool)
    sc = np.zeros(nc, bool)
    sp[:] = np.inf
    min_val = 0.0
    while True:
        sr[i] = True
        rem = remaining[:num]
        r = min_val + c[i, rem] - u[i] - v[rem]
        better = r < sp[rem]
        path[rem[better]] = i
        sp[rem[better]] = r[better]
        s = sp[rem]
        lowest = s.min()
        at_min = s == lowest
        free = at_min & (row4col[rem] == -1)
        index = int(np.flatnonzero(free)[-1]) if free.any() else int(np.argmax(at_min))
        min_val = float(lowest)
        j = int(rem[index])
        if min_val == np.inf:
            raise ValueError("cost matrix is infeasible")
        sc[j] = True
        remaining[index] = remaining[num - 1]
        num -= 1
        if row4col[j] == -1:
            return j, min_val, sr, sc
        i = int(row4col[j])
