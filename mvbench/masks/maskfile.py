"""Ground-plane evaluation masks: file IO and point lookup only (generation lives elsewhere).

A mask is a boolean array indexed ``[gx, gy]`` on its own :class:`GroundGrid` (often coarser than
the dataset's, e.g. 10 cm). A world point (metres) is inside when
``array[floor((x - x0) / cell), floor((y - y0) / cell)]`` is True; points off the mask's grid
are outside. On disk: ``<name>.mask.json`` (grid spec, provenance) + the ``.npy`` it names.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mvbench.errors import FormatError, MvbenchError, UsageError
from mvbench.grid import WILDTRACK_GRID, GroundGrid

MASK_VERSION = 1
#: Cells are found by floor((x - x0) / cell + CELL_TOL).
CELL_TOL = 1e-9

#: Named grids for importing bare ``.npy`` masks. 'mvchm-wildtrack' is MvCHM's ``n_mask.npy``:
#: uint8 120 x 360 on 10 cm cells over the Wildtrack grid, index [gx/4, gy/4], 1 = keep.
MASK_GRIDS: dict[str, GroundGrid] = {
    "mvchm-wildtrack": WILDTRACK_GRID.coarsen(4),
    "wildtrack": WILDTRACK_GRID,
    "wildtrack-10cm": WILDTRACK_GRID.coarsen(4),
}

#: Published mask files mvbench knows, by file sha256: where each comes from (repository@commit:path).
#: Recorded next to a compared or imported file's path, so a mask's provenance names its source.
PUBLISHED_MASKS: dict[str, str] = {
    "5ee713dc838feeff97b4ed3b540ac464d965e9c83a92b5782ea4396f164ca1ca":
        "Jiahao-Ma/MvCHM@adfc74ddea0f0d1f6c4ad79e82328e08cde3d6ba:n_mask.npy",
}


def cited_file(path) -> dict:
    """How a mask's provenance names an input file: its path as a user has it (``$MVBENCH_DATA/...``),
    its sha256 and, for a published file, its source (repository@commit:path)."""
    from mvbench.datasets.datapaths import portable_path
    from mvbench.fileio import sha256_file
    sha = sha256_file(path)
    out = {"path": portable_path(path), "sha256": sha}
    if sha in PUBLISHED_MASKS:
        out["source"] = PUBLISHED_MASKS[sha]
    return out


@dataclass
class Mask:
    """A boolean ground mask on ``grid`` (``array.shape == grid.shape``), with its metadata."""

    grid: GroundGrid
    array: np.ndarray
    meta: dict = field(default_factory=dict)
    path: str | None = None
    array_path: str | None = None     # the .npy a .mask.json names

    @property
    def files(self) -> list[str]:
        """The files it was read from."""
        return [p for p in (self.path, self.array_path) if p is not None]

    def __post_init__(self):
        self.array = np.asarray(self.array).astype(bool)
        if self.array.shape != (self.grid.nx, self.grid.ny):
            raise FormatError(f"mask array has shape {self.array.shape}, its grid needs "
                              f"{(self.grid.nx, self.grid.ny)}", self.path)

    def contains(self, xy) -> np.ndarray:
        """Boolean (...,): the mask cell under each world point (metres) is True."""
        xy = np.asarray(xy, dtype=np.float64)
        # + CELL_TOL: a point on a cell edge (e.g. a 2.5 cm grid point, whose metres carry float
        # noise) falls in the cell that starts there, as integer division of grid indices says
        c = np.floor((xy - np.asarray(self.grid.origin)) / self.grid.cell + CELL_TOL)
        ok = np.isfinite(c).all(axis=-1)
        # clipped before the cast: a 1e300 m coordinate must not overflow int64 (it is outside anyway)
        c = np.where(np.isfinite(c), np.clip(c, -1, max(self.grid.nx, self.grid.ny)), -1).astype(np.int64)
        gx, gy = c[..., 0], c[..., 1]
        ok &= (gx >= 0) & (gx < self.grid.nx) & (gy >= 0) & (gy < self.grid.ny)
        out = np.zeros(gx.shape, bool)
        out[ok] = self.array[gx[ok], gy[ok]]
        return out

    @property
    def kept_cells(self) -> int:
        return int(self.array.sum())

    @property
    def area_m2(self) -> float:
        return self.kept_cells * self.grid.cell ** 2

    def describe(self) -> str:
        src = self.path or self.meta.get("method", "mask")
        return (f"{src} ({self.kept_cells} of {self.grid.size} cells of {self.grid.cell * 100:g} cm kept, "
                f"{self.area_m2:.1f} m²)")


def parse_grid_spec(spec) -> GroundGrid:
    """A grid from a name in :data:`MASK_GRIDS`, a dict, a JSON string or 'x0,y0,cell,nx,ny'."""
    g = _parse_grid_spec(spec)
    problem = grid_problem(g)
    if problem:
        raise UsageError(f"bad mask grid spec {spec!r}: {problem}")
    return g


def _parse_grid_spec(spec) -> GroundGrid:
    if isinstance(spec, GroundGrid):
        return spec
    if isinstance(spec, dict):
        return GroundGrid.from_dict(spec)
    s = str(spec).strip()
    if s.lower() in MASK_GRIDS:
        return MASK_GRIDS[s.lower()]
    if s.startswith("{"):
        try:
            return GroundGrid.from_dict(json.loads(s))
        except (json.JSONDecodeError, RecursionError) as e:
            raise UsageError(f"bad grid spec JSON: {e}") from None
    parts = s.split(",")
    if len(parts) == 5:
        try:
            x0, y0, cell = (float(v) for v in parts[:3])
            nx, ny = (int(v) for v in parts[3:])
            return GroundGrid((x0, y0), cell, (nx, ny))
        except ValueError:
            pass
    raise UsageError(f"bad mask grid spec {spec!r}",
                     hint="use " + ", ".join(MASK_GRIDS) + ", 'x0,y0,cell,nx,ny' (metres) or a JSON grid")


def load_mask(path: str | Path, grid=None) -> Mask:
    """Read a ``.mask.json`` (its grid inside) or a bare ``.npy`` with an explicit ``grid`` spec."""
    p = Path(path)
    if not p.exists():
        raise FormatError("mask file not found", p)
    if p.suffix.lower() == ".npy":
        if grid is None:
            raise UsageError("a bare .npy mask needs its grid", p,
                             hint="pass --mask-grid (e.g. mvchm-wildtrack for MvCHM's n_mask.npy) "
                                  "or use a .mask.json")
        g = parse_grid_spec(grid)
        arr = read_npy(p)
        if arr.shape != (g.nx, g.ny):
            raise FormatError(f"array shape {arr.shape} does not fit grid {g.nx}x{g.ny}", p,
                              hint="check --mask-grid")
        if arr.dtype != bool and not np.isin(np.unique(arr), [0, 1]).all():
            raise FormatError("mask values must be 0/1 or boolean", p)
        return Mask(g, arr >= 1 if arr.dtype != bool else arr,
                    {"mvbench_mask": MASK_VERSION, "method": f"imported {p.name}", "grid_spec": str(grid)},
                    str(p))
    doc = _read_mask_json(p)
    if grid is not None:
        raise UsageError("--mask-grid is only for bare .npy masks; a .mask.json carries its grid", p)
    g = _grid_of(doc, p)
    arr_path = _array_path(doc, p)
    arr = read_npy(arr_path)
    if arr.shape != (g.nx, g.ny):
        raise FormatError(f"array shape {arr.shape} does not match the grid {g.nx}x{g.ny}", arr_path)
    m = Mask(g, arr, doc, str(p), str(arr_path))
    kept = doc.get("kept_cells")
    if kept is not None and (isinstance(kept, bool) or not isinstance(kept, int) or kept != m.kept_cells):
        raise FormatError(f"kept_cells says {kept!r}, the array keeps {m.kept_cells}", p)
    return m


def _read_mask_json(p: Path) -> dict:
    from mvbench.fileio import read_json
    doc = read_json(check_input(p), "mask file", label="invalid mask JSON")
    if not isinstance(doc, dict) or doc.get("mvbench_mask") != MASK_VERSION:
        raise FormatError(f"not an mvbench mask (needs \"mvbench_mask\": {MASK_VERSION})", p)
    return doc


def _grid_of(doc: dict, p: Path) -> GroundGrid:
    """The mask's grid: a positive, finite cell, a positive shape and a finite origin."""
    if "grid" not in doc:
        raise FormatError("mask JSON lacks 'grid'", p)
    d = doc["grid"]

    def numbers(v, n, kind=(int, float)):
        return isinstance(v, list) and len(v) == n and all(isinstance(x, kind) and not isinstance(x, bool) for x in v)
    if not (isinstance(d, dict) and numbers([d.get("cell")], 1) and numbers(d.get("origin"), 2)
            and numbers(d.get("shape"), 2, int)):
        raise FormatError("mask grid needs numbers: origin [x, y] and cell (metres), shape [nx, ny] (integers)", p)
    try:
        g = GroundGrid.from_dict(doc["grid"])
    except (UsageError, AttributeError, OverflowError) as e:
        detail = e.detail if isinstance(e, UsageError) else "grid spec needs origin [x, y], cell and shape [nx, ny]"
        raise FormatError(f"mask grid: {detail}", p) from None
    problem = grid_problem(g)
    if problem:
        raise FormatError(f"mask grid {problem}", p)
    return g


def grid_problem(g: GroundGrid) -> str | None:
    """What makes ``g`` unusable as a mask grid (None when fine): cell, origin or shape."""
    if not (np.isfinite(g.cell) and g.cell > 0):
        return f"cell must be a positive number of metres, got {g.cell!r}"
    if not np.isfinite(g.origin).all():
        return f"origin must be finite, got {list(g.origin)}"
    if g.nx <= 0 or g.ny <= 0:
        return f"shape must be positive, got {list(g.shape)}"
    return None


def _array_path(doc: dict, p: Path) -> Path:
    """The .npy the JSON names: a file name in the JSON's own folder (no folders, no links out)."""
    name = doc.get("array")
    if not isinstance(name, str) or not name:
        raise FormatError("mask JSON lacks 'array' (the .npy file name beside it)", p)
    arr_path = p.parent / name
    if Path(name).name != name or name in (".", "..") or \
            os.path.dirname(os.path.realpath(arr_path)) != os.path.realpath(p.parent):
        raise FormatError(f"mask array {name!r} must be a file beside the JSON, not a path out of its folder", p)
    if not arr_path.exists():
        raise FormatError(f"mask array {name!r} not found beside the JSON", p)
    return arr_path


def mask_files(path) -> list[Path]:
    """The files a mask input consists of: the file, and for a ``.mask.json`` the ``.npy`` it names
    (or, where the JSON cannot be read, the conventional ``<name>.npy`` beside it)."""
    if path is None:
        return []
    p = Path(path)
    if not p.name.endswith(".mask.json"):
        return [p]
    try:
        return [p, _array_path(_read_mask_json(p), p)]
    except MvbenchError:
        return [p, p.with_name(p.name[: -len(".mask.json")] + ".npy")]


def check_input(p: Path) -> Path:
    """A mask input must be a regular file (a FIFO would hang the reader); FormatError otherwise."""
    from mvbench.fileio import check_readable
    try:
        return check_readable(p, "mask file")
    except UsageError as e:
        raise FormatError(e.detail, p) from None


def read_npy(p: Path) -> np.ndarray:
    """A 2-D numeric or boolean array from a regular .npy file; FormatError naming it otherwise."""
    import io
    from mvbench.fileio import read_bytes
    check_input(p)
    try:
        arr = np.load(io.BytesIO(read_bytes(p, "mask array")), allow_pickle=False)
    except Exception as e:  # noqa: BLE001 - numpy's header parser raises ValueError, SyntaxError,
        # tokenize.TokenError, EOFError, MemoryError... on a damaged file; every one means "not a .npy"
        raise FormatError(f"cannot read .npy: {type(e).__name__}: {e}", p) from None
    if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "biuf":
        raise FormatError("a mask array must be a numeric or boolean .npy", p)
    if arr.ndim != 2:
        raise FormatError(f"mask array must be 2-D, got shape {arr.shape}", p)
    return arr


def save_mask(path_json: str | Path, mask: Mask, force: bool = False) -> Path:
    """Write ``<name>.mask.json`` and its ``<name>.npy`` beside it (atomic, no overwrite w/o force)."""
    from mvbench.fileio import write_json_and_array

    pj = Path(path_json)
    if not pj.name.endswith(".mask.json"):
        raise UsageError("mask files are named <name>.mask.json", pj)
    npy = pj.with_name(pj.name[: -len(".mask.json")] + ".npy")
    meta = {k: v for k, v in mask.meta.items() if k not in ("grid", "array", "kept_cells", "mvbench_mask")}
    doc = {"mvbench_mask": MASK_VERSION, "dataset": meta.pop("dataset", mask.grid.name or ""),
           "grid": mask.grid.to_dict(), "array": npy.name, "method": meta.pop("method", ""),
           "parameters": meta.pop("parameters", {}), "command": meta.pop("command", ""),
           "inputs": meta.pop("inputs", {}), "use_test_labels": bool(meta.pop("use_test_labels", False)),
           "kept_cells": mask.kept_cells, **meta}
    return write_json_and_array(pj, npy, mask.array.astype(bool), doc, force)


def default_mask_path(dataset: str) -> Path:
    """``annotations/<dataset>.mask.json`` of the repository that holds the package (a checkout or
    an editable install), else the copy a wheel carries as ``mvbench/_annotations/``."""
    import mvbench

    pkg = Path(mvbench.__file__).resolve().parent
    repo = pkg.parent / "annotations" / f"{dataset}.mask.json"
    wheel = pkg / "_annotations" / f"{dataset}.mask.json"
    return repo if repo.exists() or not wheel.exists() else wheel


def resolve_mask(spec: str | None, dataset: str | None, grid=None, data_grid=None, root=None) -> Mask | None:
    """``--mask`` value -> Mask: None = no mask, 'default' = the dataset's default, else a file.
    ``data_grid``: the scored dataset's ground grid; a folder with a grid of its own (a
    config.json) has no default: the released dataset's mask covers another area."""
    if spec is None:
        return None
    if spec == "default":
        if not dataset:
            raise UsageError("--mask without a file needs --dataset (or --root) to pick the default mask")
        if data_grid is not None and _own_grid(data_grid, dataset):
            raise UsageError("--mask without a file: the default mask is the released dataset's, and this folder has "
                             "a grid of its own (config.json)", root,
                             hint="write one for it: mvbench mask ROOT --method coverage --out m.mask.json; "
                                  "--mask m.mask.json")
        from mvbench.datasets.kinds import KINDS
        known = KINDS.get(dataset.lower())
        base = known.base if known else dataset.rstrip("+").lower()
        cands = [default_mask_path(dataset.lower()), default_mask_path(base)]
        for c in cands:
            if c.exists():
                return load_mask(c)
        raise UsageError(f"no default mask for {dataset}: {cands[-1]} does not exist yet",
                         hint="pass --mask FILE (a .mask.json, or a .npy with --mask-grid, e.g. "
                              "MvCHM's n_mask.npy with --mask-grid mvchm-wildtrack)")
    return load_mask(spec, grid)


def _own_grid(grid, kind: str) -> bool:
    """Whether ``grid`` is not the standard grid of dataset kind ``kind`` (same origin, cell, shape)."""
    from mvbench.datasets.kinds import KINDS, grid_for

    if kind.lower() not in KINDS:
        return False
    same = lambda g: (tuple(map(float, g.origin)), float(g.cell), tuple(g.shape))   # noqa: E731
    return same(grid) != same(grid_for(kind.lower()))
