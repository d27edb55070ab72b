"""Spatial hashing for :func:`mvbench.evaluation.matching.strict.candidate_pairs`: (frame, cell) bucket
keys of GT points, the neighbour-bucket keys of predictions, and a lookup key -> bucket number.

Every lookup gives the same bucket numbers (the rank of the key among the distinct GT keys);
they differ only in speed and memory: a dense table for small key ranges, a bitmap with
per-word ranks (1/4 byte per key) for moderate ones, a binary search otherwise.
"""
from __future__ import annotations

import math

import numpy as np

OFFSETS = ((0, 0), (1, 0), (0, 1), (1, 1))
#: Bucket keys are int64: (frames x cells) beyond this use ranked keys instead of arithmetic ones.
MAX_KEYS = 2.0 ** 62
#: Key ranges up to TABLE_KEYS + rows use a dense table (8 bytes a key); up to BITMAP_PER_ROW x
#: rows + TABLE_KEYS a bitmap (numpy >= 2: np.bitwise_count); beyond, a binary search.
TABLE_KEYS = 1 << 20
BITMAP_PER_ROW = 64


def bucket_keys(gt_fi, gt_xy, pr_fi, pr_xy, size: float):
    """Bucket keys of the GT points, a function (offset number, slice of the predictions) ->
    their keys of that neighbour bucket, the key range, and whether keys are exact cell numbers.

    Cells of ``size`` metres from the lowest point; a prediction looks in the 2 x 2 buckets
    around the quadrant of its own cell it lies in. When the frames x cells range does not fit
    an int64 (coordinates like 1e300), the cells are ranked instead (same equalities). Column
    by column: the same floats as on the (n, 2) arrays, a fraction of the temporaries.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        lo = np.minimum(gt_xy.min(0), pr_xy.min(0))
        # floor((v - lo) / size) is monotonic in v: the largest cell is the largest value's
        hi = np.floor((np.maximum(gt_xy.max(0), pr_xy.max(0)) - lo) / size)
    f0 = int(min(gt_fi.min(), pr_fi.min()))
    nf = int(max(gt_fi.max(), pr_fi.max())) - f0 + 1
    nx, ny = float(hi[0]) + 3, float(hi[1]) + 3
    if not (math.isfinite(nx * ny) and nf * nx * ny < MAX_KEYS):
        with np.errstate(over="ignore", invalid="ignore"):
            gc = [_cells(gt_xy[:, c], lo[c], size)[0] for c in (0, 1)]
            pc, step = zip(*(_cells(pr_xy[:, c], lo[c], size) for c in (0, 1)))
        return _ranked_keys(gt_fi, np.column_stack(gc), pr_fi, np.column_stack(pc), np.column_stack(step))
    nx, ny = int(nx), int(ny)
    gkey = _int_key(gt_fi, f0, gt_xy, lo, size, nx, ny)
    step = []
    pbase = _int_key(pr_fi, f0, pr_xy, lo, size, nx, ny, step)

    def query(o: int, sl: slice) -> np.ndarray:
        ox, oy = OFFSETS[o]
        k = pbase[sl].copy()
        if ox:
            k += step[0][sl].astype(np.int64) * ny
        if oy:
            k += step[1][sl]
        return k
    return gkey, query, nf * nx * ny, True


def _cells(v: np.ndarray, lo: float, size: float) -> tuple[np.ndarray, np.ndarray]:
    """floor((v - lo) / size), and +1 / -1 (int8): towards the nearer neighbour cell."""
    f = v - lo
    f /= size
    c = np.floor(f)
    f -= c
    return c, np.where(f >= 0.5, np.int8(1), np.int8(-1))


def _int_key(fi, f0: int, xy, lo, size: float, nx: int, ny: int, steps=None) -> np.ndarray:
    """((fi - f0) * nx + cx + 1) * ny + cy + 1 in int64, in place, one cell column at a time;
    appends each column's step (+1 / -1 towards the nearer neighbour) to ``steps`` if given."""
    key = fi.astype(np.int64)
    key -= f0
    for c, n in ((0, nx), (1, ny)):
        key *= n
        if steps is None:
            f = xy[:, c] - lo[c]
            f /= size
            cell = np.floor(f, out=f)
        else:
            cell, st = _cells(xy[:, c], lo[c], size)
            steps.append(st)
        key += cell.astype(np.int64)
        del cell
        key += 1
    return key


def _ranked_keys(gt_fi, gc, pr_fi, pc, step):
    """Keys from the ranks of the (float) cells: equal cells, equal keys; no int64 overflow."""
    ng, npr = gt_fi.size, pr_fi.size
    qx = [pc[:, 0] + ox * step[:, 0] for ox, _ in OFFSETS]
    qy = [pc[:, 1] + oy * step[:, 1] for _, oy in OFFSETS]
    rx = np.unique(np.concatenate([gc[:, 0], *qx]), return_inverse=True)[1].astype(np.int64)
    ry = np.unique(np.concatenate([gc[:, 1], *qy]), return_inverse=True)[1].astype(np.int64)
    fi = np.concatenate([gt_fi] + [pr_fi] * len(OFFSETS)).astype(np.int64)
    fx = np.unique(fi * (int(rx.max()) + 1) + rx, return_inverse=True)[1].astype(np.int64)
    key = fx * (int(ry.max()) + 1) + ry
    parts = [key[ng + i * npr: ng + (i + 1) * npr] for i in range(len(OFFSETS))]
    return key[:ng], lambda o, sl: parts[o][sl], int(key.max()) + 1, False


def bucket_finder(ukey: np.ndarray, n_keys: int, n_rows: int):
    """A function: query keys (all in [0, n_keys)) -> (positions of the keys present, their
    bucket numbers = ranks in the sorted distinct keys ``ukey``)."""
    if n_keys <= TABLE_KEYS + n_rows:
        table = np.full(n_keys, -1, np.int64)
        table[ukey] = np.arange(ukey.size)

        def find(k):
            pos = table[k]
            pj = np.flatnonzero(pos >= 0)
            return pj, pos[pj]
        return find
    if n_keys <= BITMAP_PER_ROW * n_rows + TABLE_KEYS and hasattr(np, "bitwise_count"):
        return _bitmap_finder(ukey, n_keys)

    def search(k):
        pos = np.minimum(np.searchsorted(ukey, k), ukey.size - 1)
        pj = np.flatnonzero(ukey[pos] == k)
        return pj, pos[pj]
    return search


def _bitmap_finder(ukey: np.ndarray, n_keys: int):
    """One bit per key, and the number of keys present before each 64-bit word."""
    words = np.zeros((n_keys >> 6) + 1, np.uint64)
    for lo in range(0, ukey.size, 1 << 20):                 # in blocks: bounded temporaries
        u = ukey[lo:lo + (1 << 20)]
        w = u >> 6
        first = np.flatnonzero(np.r_[True, w[1:] != w[:-1]])
        bits = np.left_shift(np.uint64(1), (u & 63).astype(np.uint64))
        words[w[first]] |= np.add.reduceat(bits, first)     # distinct bits: the sum is the or
    before = np.cumsum(np.bitwise_count(words), dtype=np.int64)
    before -= np.bitwise_count(words)

    def find(k):
        w = k >> 6
        b = (k & 63).astype(np.uint64)
        word = words[w]
        pj = np.flatnonzero((word >> b) & np.uint64(1))
        w, b, word = w[pj], b[pj], word[pj]
        word &= (np.uint64(1) << b) - np.uint64(1)
        pos = before[w]
        pos += np.bitwise_count(word)
        return pj, pos
    return find
