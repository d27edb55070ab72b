"""Sorted distinct frame numbers: what ``np.unique`` and ``np.union1d`` give, without their
first call's import of ``numpy.ma`` (numpy 2.x's plain ``np.unique`` asks ``np.ma.is_masked``:
an import in each process that calls it first, a visible part of a sub-second command)."""
from __future__ import annotations

import numpy as np


def distinct(values) -> np.ndarray:
    """The distinct values of ``values`` (flattened), sorted: ``np.unique(values)``."""
    a = np.sort(np.asarray(values).reshape(-1))
    if a.size < 2:
        return a
    keep = np.empty(a.size, bool)
    keep[0] = True
    np.not_equal(a[1:], a[:-1], out=keep[1:])
    if a.dtype.kind == "f" and np.isnan(a[-1]):           # NaNs sort last; np.unique keeps one
        keep[int(np.searchsorted(a, np.nan)) + 1:] = False
    return a[keep]


def union(a, b) -> np.ndarray:
    """``np.union1d(a, b)``: the sorted distinct values of both."""
    return distinct(np.concatenate([np.asarray(a).reshape(-1), np.asarray(b).reshape(-1)]))


def member(sorted_vals: np.ndarray, x: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """``x`` in ``sorted_vals`` (``np.isin`` without its sort), given ``pos = searchsorted(sorted_vals, x)``."""
    if sorted_vals.size == 0:
        return np.zeros(x.shape, bool)
    return sorted_vals[np.minimum(pos, sorted_vals.size - 1)] == x
