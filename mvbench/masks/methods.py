"""The mask methods, each a boolean array on the output grid: coverage (cameras), margin (the
area eroded), density (train positions), import (an external array); the defaults they share.

See :mod:`mvbench.masks.generate` for how they are combined and reported. A cell (gx, gy) of a
grid covers ``[x0 + gx*cell, x0 + (gx+1)*cell)``; methods test the cell's centre.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mvbench.errors import DataError, FormatError, UsageError
from mvbench.grid import GroundGrid
from mvbench.views import visibility
from mvbench.views.visibility import ground_points

METHODS = ("coverage", "margin", "density", "import")


@dataclass(frozen=True)
class MaskDefaults:
    """The one place mask defaults are written: the API (mvbench.masks.run.mask), the methods
    below and the `mvbench mask` options all read :data:`DEFAULTS`."""

    cell: float = 0.1                        # metres
    min_views: int = 1                       # coverage
    roi_key: str = "roi_corner_points_per_view"
    margin: float = 1.0                      # metres eroded
    radius: float = 0.5                      # density: metres
    min_count: int = 1                       # density
    fill_holes: bool = True                  # density
    import_threshold: float = 0.5            # import: values >= this are kept


DEFAULTS = MaskDefaults()
#: the largest mask grid made (cells): a coverage mask needs about 100 bytes per cell while it is
#: built, so 10 M cells (1 cm on Wildtrack's 12 x 36 m) stay near 1 GB
MAX_CELLS = 10_000_000


# ---- grids ------------------------------------------------------------------------------------
def output_grid(area: GroundGrid, cell: float = DEFAULTS.cell) -> GroundGrid:
    """The mask grid: ``area``'s extent on cells of ``cell`` metres (must divide it exactly)."""
    x0, x1, y0, y1 = area.extent
    try:
        cell = float(cell)
    except (TypeError, ValueError):
        raise UsageError(f"--cell must be a number of metres, got {cell!r}") from None
    if not (math.isfinite(cell) and cell > 0):
        raise UsageError(f"--cell must be a positive number of metres, got {cell:g}")
    nx, ny = (x1 - x0) / cell, (y1 - y0) / cell
    if cell > min(x1 - x0, y1 - y0):
        raise UsageError(f"--cell {cell:g} m is larger than the {x1 - x0:g} x {y1 - y0:g} m area",
                         hint="use a cell that divides the area")
    if nx * ny > MAX_CELLS:
        raise UsageError(f"--cell {cell:g} m makes {nx:.4g} x {ny:.4g} = {nx * ny:.3g} cells on the "
                         f"{x1 - x0:g} x {y1 - y0:g} m area, over the {MAX_CELLS:,} that fit in memory",
                         hint=f"use --cell {math.sqrt((x1 - x0) * (y1 - y0) / MAX_CELLS):.2g} or larger")
    if abs(nx - round(nx)) > 1e-6 or abs(ny - round(ny)) > 1e-6:
        raise UsageError(f"--cell {cell:g} m does not divide the {x1 - x0:g} x {y1 - y0:g} m area")
    return GroundGrid(area.origin, float(cell), (int(round(nx)), int(round(ny))),
                      f"{area.name}@{cell * 100:g}cm" if area.name else "")


def check_numbers(area: GroundGrid, margin, radius, min_count, import_threshold) -> dict:
    """The numeric options of every method, checked on ``area`` (the detection area) before any
    work: finite, and within what can keep a cell; returns them as numbers."""
    from mvbench.bounds import check_number
    x0, x1, y0, y1 = area.extent
    reach = math.ceil(100 * math.hypot(x1 - x0, y1 - y0)) / 100   # beyond the area's diagonal: nothing more
    return {"margin": check_number("--margin (metres)", margin, 0, min(x1 - x0, y1 - y0) / 2, hi_ok=False),
            "radius": check_number("--radius (metres)", radius, 0, reach),
            "min_count": check_number("--min-count", min_count, 1, integer=True),
            "import_threshold": check_number("--import-threshold", import_threshold)}


def cell_centres(grid: GroundGrid) -> np.ndarray:
    """World xy (m) of every cell's centre, (nx, ny, 2), index [gx, gy]."""
    gx, gy = np.meshgrid(np.arange(grid.nx) + 0.5, np.arange(grid.ny) + 0.5, indexing="ij")
    return grid.cell_to_xy(np.stack([gx, gy], axis=-1))


def resample(arr: np.ndarray, src: GroundGrid, dst: GroundGrid) -> np.ndarray:
    """A mask on ``src`` looked up at ``dst``'s cell centres (outside ``src``: False)."""
    from mvbench.masks.maskfile import Mask
    return Mask(src, arr).contains(cell_centres(dst))


# ---- polygons and ROIs ------------------------------------------------------------------------
def points_in_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule: which of ``pts`` (N, 2) lie inside the polygon ``poly`` (M, 2)."""
    pts = np.asarray(pts, dtype=np.float64)
    poly = np.asarray(poly, dtype=np.float64)
    inside = np.zeros(len(pts), dtype=bool)
    if len(poly) < 3:
        return inside
    x, y = pts[:, 0], pts[:, 1]
    xj, yj = poly[-1]
    for xi, yi in poly:
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = ((yi > y) != (yj > y)) & (x < (xj - xi) * (y - yi) / (yj - yi) + xi)
        inside ^= cross
        xj, yj = xi, yi
    return inside


@dataclass
class ViewROI:
    """Per-view image regions in pixels: keep inside ``keep`` (None = whole image), drop ``drop``."""

    keep: np.ndarray | None
    drop: list[np.ndarray] = field(default_factory=list)


def read_rois(path, cameras, key: str = DEFAULTS.roi_key) -> list[ViewROI]:
    """MVAug/MVFlow SceneSetConfig JSON -> one ViewROI per camera, scaled to the camera's image.

    Uses ``key`` (default the hand-drawn ``roi_corner_points_per_view``) and
    ``occluded_area_corner_points_per_view``; ``frame_size`` is [height, width].
    """
    from mvbench.fileio import read_json
    p = Path(path)
    doc = read_json(p, "ROI file", label="malformed ROI JSON")
    if not isinstance(doc, dict) or key not in doc:
        raise FormatError(f"ROI file has no {key!r}", p, hint="expected an MVAug/MVFlow SceneSetConfig JSON")
    polys = doc[key]
    if not isinstance(polys, list) or len(polys) != len(cameras):
        n = len(polys) if isinstance(polys, list) else type(polys).__name__
        raise FormatError(f"{key} has {n} views, the rig has {len(cameras)} cameras", p)
    size = doc.get("frame_size", [None, None])
    occl = doc.get("occluded_area_corner_points_per_view", [[] for _ in cameras])
    if not (isinstance(size, list) and len(size) == 2 and all(v is None or isinstance(v, (int, float)) for v in size)
            and isinstance(occl, list)):
        raise FormatError("frame_size must be [height, width] and occluded_area_corner_points_per_view a list", p)
    fh, fw = size
    out = []
    for v, cam in enumerate(cameras):
        w, h = cam.image_size
        sx, sy = (w / fw, h / fh) if fw and fh else (1.0, 1.0)
        try:
            keep = np.asarray(polys[v], dtype=np.float64).reshape(-1, 2) * (sx, sy)
            drop = [np.asarray(q, dtype=np.float64).reshape(-1, 2) * (sx, sy) for q in (occl[v] if v < len(occl) else [])]
        except (TypeError, ValueError):
            raise FormatError(f"view {v}: polygons must be lists of [u, v] pixels", p, key) from None
        out.append(ViewROI(keep if len(keep) >= 3 else None, [d for d in drop if len(d) >= 3]))
    return out


# ---- methods --------------------------------------------------------------------------------
def views_seeing(cameras, grid: GroundGrid, rois: list[ViewROI] | None = None) -> np.ndarray:
    """(nx, ny) int: how many cameras see each cell centre (in front, in the image, in its ROI)."""
    P = ground_points(cell_centres(grid).reshape(-1, 2))
    if rois is None:
        return visibility.views_seeing(cameras, P, distort=True).reshape(grid.nx, grid.ny)
    count = np.zeros(len(P), dtype=np.int64)
    for v, cam in enumerate(cameras):
        uv = cam.project(P, distort=True)
        ok = cam.in_image(uv)                  # as visibility.sees, keeping uv for the ROI test
        r = rois[v]
        idx = np.flatnonzero(ok)
        if r.keep is not None:
            ok[idx] = points_in_polygon(uv[idx], r.keep)
        for d in r.drop:
            idx = np.flatnonzero(ok)
            ok[idx] &= ~points_in_polygon(uv[idx], d)
        count += ok
    return count.reshape(grid.nx, grid.ny)


def coverage_mask(cameras, grid: GroundGrid, min_views: int = DEFAULTS.min_views, rois=None) -> np.ndarray:
    """Cells seen by at least ``min_views`` cameras."""
    if min_views < 1 or min_views > len(cameras):
        raise UsageError(f"--min-views must be 1..{len(cameras)} for this rig, got {min_views}")
    return views_seeing(cameras, grid, rois) >= min_views


def erode(arr: np.ndarray, metres: float, cell: float) -> np.ndarray:
    """Cells whose centre lies at least ``metres`` inside the kept region (outside the grid = not kept)."""
    from scipy import ndimage
    if metres <= 0:
        return arr.copy()
    padded = np.pad(arr.astype(bool), 1)
    # distance (cells) from a kept centre to the nearest dropped centre; the border lies half a cell before it
    d = ndimage.distance_transform_edt(padded)[1:-1, 1:-1]
    return (d - 0.5) * cell >= metres - 1e-9


def margin_mask(grid: GroundGrid, metres: float) -> np.ndarray:
    """The detection area eroded by ``metres``."""
    if metres < 0:
        raise UsageError(f"--margin must be >= 0, got {metres}")
    return erode(np.ones((grid.nx, grid.ny), bool), metres, grid.cell)


def point_cells(xy, grid: GroundGrid) -> np.ndarray:
    """(N, 2) int cells under world points, with the same edge rule as ``Mask.contains``."""
    from mvbench.masks.maskfile import CELL_TOL
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return np.floor((xy - np.asarray(grid.origin)) / grid.cell + CELL_TOL).astype(np.int64)


def occupancy(xy: np.ndarray, grid: GroundGrid) -> np.ndarray:
    """(nx, ny) int: positions (N, 2) m per cell (positions off the grid are ignored)."""
    c = point_cells(xy, grid)
    ok = (c[:, 0] >= 0) & (c[:, 0] < grid.nx) & (c[:, 1] >= 0) & (c[:, 1] < grid.ny)
    out = np.zeros((grid.nx, grid.ny), dtype=np.int64)
    np.add.at(out, (c[ok, 0], c[ok, 1]), 1)
    return out


def disc_counts(occ: np.ndarray, radius_cells: float) -> np.ndarray:
    """For every cell, the sum of ``occ`` over the cells whose centres lie within ``radius_cells``."""
    from scipy import signal
    r = int(np.floor(radius_cells + 1e-9))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    disc = (xx ** 2 + yy ** 2 <= radius_cells ** 2 + 1e-9).astype(np.float64)
    out = signal.fftconvolve(occ.astype(np.float64), disc, mode="same")
    return np.rint(out).astype(np.int64)


def density_mask(xy: np.ndarray, grid: GroundGrid, radius: float = DEFAULTS.radius,
                 min_count: int = DEFAULTS.min_count, fill_holes: bool = DEFAULTS.fill_holes) -> np.ndarray:
    """Cells with at least ``min_count`` positions within ``radius`` m of their centre (with 1:
    the occupied cells dilated by ``radius``); enclosed holes filled."""
    from scipy import ndimage
    if radius < 0 or min_count < 1:
        raise UsageError("--radius must be >= 0 and --min-count >= 1")
    occ = occupancy(xy, grid)
    if not occ.any():
        raise UsageError("no annotated positions fall on the mask grid")
    out = disc_counts(occ, radius / grid.cell) >= min_count
    return ndimage.binary_fill_holes(out) if fill_holes else out


def load_external(path, grid_spec, transpose: bool = False, threshold: float = DEFAULTS.import_threshold, flip=()):
    """An external mask array (.npy, or a .mask.json) -> (bool array, its GroundGrid).

    ``grid_spec``: see :func:`mvbench.masks.maskfile.parse_grid_spec` ('mvchm-wildtrack', 'x0,y0,cell,nx,ny', ...);
    ``transpose`` for arrays indexed [gy, gx]; ``flip`` axes ('x', 'y') counted from the far end;
    values ``>= threshold`` are kept.
    """
    from mvbench.masks.maskfile import load_mask, parse_grid_spec, read_npy
    p = Path(path)
    if p.name.endswith(".mask.json"):
        m = load_mask(p)
        return m.array, m.grid
    if p.suffix.lower() != ".npy":
        raise UsageError("--import takes a .npy array (with --import-grid) or a .mask.json", p)
    if grid_spec is None:
        raise UsageError("an imported .npy needs its grid", p,
                         hint="pass --import-grid, e.g. mvchm-wildtrack for MvCHM's n_mask.npy")
    if not os.path.lexists(p):
        raise DataError("mask file not found", p)
    arr = read_npy(p)                          # a regular file holding a 2-D numeric or boolean array
    if transpose:
        arr = arr.T
    g = parse_grid_spec(grid_spec)
    if arr.shape != (g.nx, g.ny):
        raise FormatError(f"array shape {arr.shape} does not fit the grid {g.nx}x{g.ny}", p,
                          hint="check --import-grid / --import-transpose")
    bad = int(np.count_nonzero(~np.isfinite(arr))) if arr.dtype.kind == "f" else 0
    if bad:
        raise FormatError(f"{bad} of the array's {arr.size} values are NaN or infinite", p,
                          hint="a mask array holds finite numbers (or booleans)")
    for ax in flip:
        arr = arr[::-1] if ax == "x" else arr[:, ::-1]
    return np.asarray(arr) >= threshold, g
