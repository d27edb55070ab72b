"""Sanity checks of a detection table against the dataset's area.

:func:`check_area` and :func:`suggest_layouts` turn coordinates that look swapped, mis-scaled or
mostly outside the area into an error naming the option that fixes it.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from mvbench.errors import FormatError
from mvbench.evaluation.files.frameset import distinct
from mvbench.evaluation.files.layouts import PRESETS, Layout, parse_unit
from mvbench.evaluation.files.readers import RawTable, to_table
from mvbench.grid import GroundGrid


def _col(df, name: str) -> np.ndarray:
    """A column of a table (DataFrame or dict of arrays) as a numpy array."""
    return np.asarray(df[name])


# ---------------------------------------------------------------------------------------------
# sanity checks
# ---------------------------------------------------------------------------------------------
_ALT_UNITS: tuple[str | float, ...] = ("grid", "cm", "m", 0.1, 0.2)


def inside_fraction(df, grid: GroundGrid, tol: float = 0.0) -> float:
    """Fraction of rows of ``df`` (metres) inside ``grid``'s area grown by ``tol`` m (1.0 if empty)."""
    if len(df["frame"]) == 0:
        return 1.0
    x, y = _col(df, "x"), _col(df, "y")
    x0, x1, y0, y1 = grid.extent
    ok = (x >= x0 - tol) & (x < x1 + tol) & (y >= y0 - tol) & (y < y1 + tol)
    return float(ok.mean())


def suggest_layouts(raw: RawTable, layout: Layout, grid: GroundGrid, gt=None, radius: float = 0.5,
                    split_frames=None) -> list[tuple[str, float, float | None]]:
    """Other axis/unit readings of ``raw`` that fit ``grid`` (and ``gt``, if given) better.

    Returns ``[(options, inside_fraction, gt_hit_fraction|None), ...]``, best first, for readings
    that put >= 95 % of points inside the area (and, with ``gt``, hit a GT point within
    ``radius`` for >= 50 % of predictions).
    """
    out = []
    for axes in ("xy", "yx"):
        for unit in _ALT_UNITS:
            if axes == layout.axes and unit == layout.unit:
                continue
            alt = replace(layout, axes=axes, unit=unit, origin=None if unit != layout.unit else layout.origin,
                          flip=(1, 1) if unit != layout.unit else layout.flip)
            try:
                df = to_table(raw, alt, grid, split_frames)
            except Exception:
                continue
            ins = inside_fraction(df, grid)
            if ins < 0.95:
                continue
            hit = gt_hit_fraction(gt, df, radius) if gt is not None else None
            if gt is not None and (hit is None or hit < 0.5):      # no GT to compare with: no evidence
                continue
            opts = []
            if axes != layout.axes:
                opts.append(f"--axes {axes}")
            if unit != layout.unit:
                opts.append(f"--unit {alt.unit_str()}")
            out.append((" ".join(opts), ins, hit))
    out.sort(key=lambda t: (-(t[2] if t[2] is not None else 0), -t[1], len(t[0])))
    return out


def gt_hit_fraction(gt, pred, radius: float = 0.5) -> float | None:
    """Fraction of predictions lying within ``radius`` m of some GT point of their frame."""
    if gt is None or len(pred["frame"]) == 0 or len(gt["frame"]) == 0:
        return None
    from scipy.spatial import cKDTree

    frames = np.union1d(_col(gt, "frame"), _col(pred, "frame"))
    sep = 10.0 * radius + 1e3

    def pts(df):
        fi = np.searchsorted(frames, _col(df, "frame"))
        return np.stack([_col(df, "x"), _col(df, "y"), fi * sep], -1)
    tree = cKDTree(pts(gt))
    d, _ = tree.query(pts(pred), k=1, distance_upper_bound=radius + 1e-9)
    return float(np.isfinite(d).mean())


def check_area(df, raw: RawTable, layout: Layout, grid: GroundGrid, what: str = "predictions",
               split_frames=None, warn=None, advice=None) -> None:
    """Error when most points lie outside ``grid`` (naming the reading that fits); warn on a few.

    ``warn`` is a callable taking one message (the CLI prints it); ``None`` ignores warnings.
    ``advice``: a callable turning the options of the reading that fits (``--axes yx``) into
    what the hint tells the user to do (default: pass them); files without such options
    (track files) word it their own way.
    """
    n = len(df["frame"])
    if n == 0:
        return
    # a file quantised to cells coarser than the grid may round border points just past its edge
    tol = 0.5 * layout.unit if isinstance(layout.unit, float) else 0.0
    ins = inside_fraction(df, grid, tol)
    if ins >= 1.0:
        return
    n_out = int(round((1 - ins) * n))
    x0, x1, y0, y1 = grid.extent
    area = f"the {grid.name or 'grid'} area (x {x0:g}..{x1:g} m, y {y0:g}..{y1:g} m)"
    if ins < 0.5:
        alts = suggest_layouts(raw, layout, grid, split_frames=split_frames)
        hint = (f"read with {alts[0][0]}, {alts[0][1]:.0%} are inside; "
                + (advice(alts[0][0]) if advice is not None else f"pass {alts[0][0]} (for one file "
                   "of several: PATH@FORMAT)"
                   + (f" (or a preset: {', '.join(_presets_matching(layout, alts[0][0]))})" if _presets_matching(layout, alts[0][0]) else ""))
                if alts else "check --format/--axes/--unit and --dataset")
        raise FormatError(f"{n_out} of {n} {what} ({1 - ins:.0%}) lie outside {area} when read as "
                          f"{layout.describe()}", raw.path, hint=hint)
    if warn is not None:
        warn(f"{raw.path}: {n_out} of {n} {what} lie outside {area}")


def check_spread(df, raw: RawTable, layout: Layout, grid: GroundGrid, what: str = "predictions",
                 split_frames=None, advice=None) -> None:
    """Error when >= 20 points all fall in a box under 5 % of the area's width and height.

    That is what metres read as grid cells (or cells read as metres) look like. ``advice``: as
    in :func:`check_area`.
    """
    n = len(df["frame"])
    if n < 20:
        return
    x0, x1, y0, y1 = grid.extent
    wx = float(np.ptp(_col(df, "x")))
    wy = float(np.ptp(_col(df, "y")))
    if wx >= 0.05 * (x1 - x0) or wy >= 0.05 * (y1 - y0):
        return
    alts = [a for a in suggest_layouts(raw, layout, grid, split_frames=split_frames)
            if _spread_ok(raw, layout, grid, a[0], split_frames)]
    hint = ((advice(alts[0][0]) if advice is not None else f"pass {alts[0][0]}") if alts
            else "check --unit (grid, cm, m, cell=<metres>)")
    raise FormatError(f"all {n} {what} lie within {wx:.2f} m x {wy:.2f} m when read as "
                      f"{layout.describe()}: that looks like the wrong unit", raw.path, hint=hint)


def check_fit(raw: RawTable, layout: Layout, grid: GroundGrid, gt, matched: int, n: int, radius: float,
              split_frames=None, what: str = "predictions", advice=None, below: float = 0.2) -> None:
    """Error when only ``matched`` of ``n`` (>= 20) points match ``gt`` as read (under ``below``,
    20 %) and another axis/unit reading puts >= 50 % of them, and twice the share as read, within
    ``radius`` of a GT point of their frame: swapped axes that still fit the area, or the wrong
    unit. ``advice``: as in :func:`check_area` (default: pass the options, or --no-check)."""
    if n < 20 or matched >= below * n:
        return
    alts = [a for a in suggest_layouts(raw, layout, grid, gt, radius, split_frames) if a[2] >= 2 * matched / n]
    if alts:
        opts, ins, hit = alts[0]
        raise FormatError(f"only {matched} of {n} {what} match GT as read "
                          f"({layout.describe()}); read with {opts}, {hit:.0%} lie within {radius:g} m of a GT point",
                          raw.path, hint=(advice(opts) if advice is not None
                                          else f"pass {opts} (or --no-check to score the file as read)"))


def frame_convention(frames, scored) -> str | None:
    """How frame numbers ``frames`` that are not among the ``scored`` frames may be numbered:
    'indices into the split' (0 .. n - 1), 'offsets from the split's first frame', or None."""
    f = np.asarray(frames, np.int64)
    sf = np.unique(np.asarray(scored, np.int64))
    if f.size == 0 or sf.size == 0:
        return None
    if f.min() >= 0 and f.max() < sf.size:
        return "0-based indices into the split"
    if np.isin(f + sf[0], sf).all():
        return "offsets from the split's first frame"
    return None


def _spread_ok(raw, layout, grid, opts, split_frames) -> bool:
    lay = layout
    toks = opts.split()
    for k, v in zip(toks[::2], toks[1::2]):
        lay = replace(lay, axes=v) if k == "--axes" else replace(lay, unit=parse_unit(v), origin=None, flip=(1, 1))
    df = to_table(raw, lay, grid, split_frames)
    x0, x1, y0, y1 = grid.extent
    return bool(np.ptp(df["x"]) >= 0.05 * (x1 - x0) or np.ptp(df["y"]) >= 0.05 * (y1 - y0))


def _presets_matching(layout: Layout, opts: str) -> list[str]:
    want = {"axes": layout.axes, "unit": layout.unit}
    toks = opts.split()
    for k, v in zip(toks[::2], toks[1::2]):
        if k == "--axes":
            want["axes"] = v
        elif k == "--unit":
            want["unit"] = parse_unit(v)
    return [n for n, p in PRESETS.items()
            if p.kind == layout.kind and p.ncols == layout.ncols and p.axes == want["axes"]
            and p.unit == want["unit"] and p.frames == layout.frames and n != layout.name]


def duplicate_rows(df) -> int:
    """Number of rows that repeat an earlier (frame, x, y).

    A 64-bit hash of each row finds the candidates (one sort of the hashes); only rows whose hash
    repeats are compared exactly, so the usual answer (no duplicate) costs one sort.
    """
    n = len(df["frame"])
    if n < 2:
        return 0
    f = _col(df, "frame").astype(np.int64, copy=False)
    with np.errstate(over="ignore"):             # in place: two 8-byte buffers, no temporaries
        h = f.view(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
        t = np.empty(n, np.float64)
        for c, k in (("x", 0xC2B2AE3D27D4EB4F), ("y", 0x165667B19E3779F9)):
            t[:] = _col(df, c)
            t += 0.0                              # -0.0 == 0.0, as np.unique says
            tu = t.view(np.uint64)
            tu *= np.uint64(k)
            h ^= tu
        del t, tu
    rows = _repeated_hashes(h)
    if rows.size == 0:
        return 0
    xy = [_col(df, c)[rows].astype(np.float64) + 0.0 for c in "xy"]
    key = np.column_stack([f[rows].astype(np.float64)] + xy)
    key = key[np.lexsort(key.T[::-1])]           # rows in order: a repeat sits beside its first
    return int((key[1:] == key[:-1]).all(axis=1).sum())


def _repeated_hashes(h: np.ndarray) -> np.ndarray:
    """Indices of the entries of ``h`` whose value occurs more than once (one plain sort of the
    values — much faster than an argsort or a hash table at 10 M rows — then a lookup of the
    few repeated values)."""
    hs = np.sort(h)
    same = hs[1:] == hs[:-1]
    if not same.any():
        return np.zeros(0, np.int64)
    dv = distinct(hs[1:][same])                  # few: a binary search per row beats np.isin's sort
    i = np.minimum(np.searchsorted(dv, h), dv.size - 1)
    return np.flatnonzero(dv[i] == h)
