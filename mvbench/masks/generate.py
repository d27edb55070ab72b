"""Where may we score? Ground-plane evaluation masks from calibration, train labels or a file.

Methods (each gives a boolean array on the output grid; several are combined by intersection):

- ``coverage``: cells whose centre is in front of and inside the image of at least ``k``
  cameras (optionally inside per-view image ROI polygons, e.g. MVAug's SceneSetConfigs);
- ``margin``: the detection area eroded by ``d`` metres;
- ``density``: cells with at least ``min_count`` annotated positions of the **train** split within
  ``r`` metres (with 1: the train positions dilated by ``r``), enclosed holes filled; test labels
  only with ``use_test_labels``;
- ``import``: an external array with its grid mapping (e.g. MvCHM's ``n_mask.npy``).

File IO (``Mask``, ``save_mask``, ``load_mask``) lives in :mod:`mvbench.masks.maskfile`. A cell (gx, gy)
of a grid covers ``[x0 + gx*cell, x0 + (gx+1)*cell)``; methods test the cell's centre.
The methods live in :mod:`mvbench.masks.methods`; this module combines them, reports and records
provenance.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mvbench.datasets.kinds import get_kind
from mvbench.errors import DataError, UsageError
from mvbench.grid import GroundGrid
from mvbench.masks.methods import (DEFAULTS, MAX_CELLS, METHODS, MaskDefaults, ViewROI, cell_centres,  # noqa: F401
                                   check_numbers, coverage_mask, density_mask, disc_counts, erode, load_external, margin_mask,
                                   occupancy, output_grid, point_cells, points_in_polygon, read_rois, resample,
                                   views_seeing)  # re-exported: generate is the package's mask API


# ---- reports ---------------------------------------------------------------------------------
def edge_distance(arr: np.ndarray, grid: GroundGrid, xy: np.ndarray) -> np.ndarray:
    """Distance (m) from each position inside the mask to the nearest dropped cell of the grid
    (the mask's own cut; the grid's border does not count): NaN outside, inf if nothing is dropped."""
    from scipy import ndimage
    from mvbench.masks.maskfile import Mask
    if arr.all():
        d = np.full(arr.shape, np.inf)
    else:
        d = (ndimage.distance_transform_edt(np.pad(arr, 1, constant_values=True))[1:-1, 1:-1] - 0.5) * grid.cell
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    inside = Mask(grid, arr).contains(xy)
    c = point_cells(xy, grid)
    out = np.full(len(xy), np.nan)
    out[inside] = d[c[inside, 0], c[inside, 1]]
    return out


def mask_stats(arr: np.ndarray, grid: GroundGrid, area: GroundGrid, train_xy, test_xy) -> dict:
    """Area kept, fraction of train / test GT inside, their distances to the mask edge."""
    from mvbench.masks.maskfile import Mask
    m = Mask(grid, arr)
    out = {"kept_cells": m.kept_cells, "cells": grid.size, "cell_m": grid.cell, "area_m2": round(m.area_m2, 4),
           "area_fraction": round(m.area_m2 / area.area_m2, 6)}
    for name, xy in (("train", train_xy), ("test", test_xy)):
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        inside = m.contains(xy)
        d = edge_distance(arr, grid, xy)
        d = d[np.isfinite(d)]  # NaN: outside; inf: the mask drops nothing
        out[name] = {"points": int(len(xy)), "inside": int(inside.sum()),
                     "fraction_inside": round(float(inside.mean()), 6) if len(xy) else None,
                     "edge_distance_min_m": round(float(d.min()), 4) if len(d) else None,
                     "edge_distance_p05_m": round(float(np.quantile(d, 0.05)), 4) if len(d) else None}
    return out


def iou(a: np.ndarray, ga: GroundGrid, b: np.ndarray, gb: GroundGrid) -> float:
    """IoU of two masks, both looked up at the cell centres of the finer grid over ``ga``'s extent
    and ``gb``'s (their union bounding box)."""
    cell = min(ga.cell, gb.cell)
    ax0, ax1, ay0, ay1 = ga.extent
    bx0, bx1, by0, by1 = gb.extent
    x0, y0 = min(ax0, bx0), min(ay0, by0)
    nx, ny = int(np.ceil((max(ax1, bx1) - x0) / cell - 1e-9)), int(np.ceil((max(ay1, by1) - y0) / cell - 1e-9))
    g = GroundGrid((x0, y0), cell, (nx, ny))
    A, B = resample(a, ga, g), resample(b, gb, g)
    union = np.logical_or(A, B).sum()
    return float(np.logical_and(A, B).sum() / union) if union else float("nan")


# ---- provenance ------------------------------------------------------------------------------
def file_hashes(paths) -> dict[str, str]:
    from mvbench.fileio import sha256_file
    return {str(p): sha256_file(p) for p in paths}


def combined_hash(paths) -> str:
    """sha256 over the sorted (file name, sha256) pairs of many files (e.g. annotation frames)."""
    from mvbench.fileio import sha256_file
    h = hashlib.sha256()
    for p in sorted(Path(q) for q in paths):
        h.update(f"{p.name} {sha256_file(p)}\n".encode())
    return h.hexdigest()


# ---- the whole generation ----------------------------------------------------------------------
@dataclass
class MaskResult:
    """A generated mask with its report (``mask.meta`` holds method, parameters, inputs)."""

    mask: "object"                      # mvbench.masks.maskfile.Mask
    parts: dict[str, np.ndarray]        # method -> its own array (before intersection)
    report: dict
    train_xy: np.ndarray
    test_xy: np.ndarray
    compare: tuple | None = None        # (array, grid, label)

    def text(self) -> str:
        r = self.report
        s = r["mask"]
        lines = [f"mask      {r['dataset']}: {' & '.join(r['methods'])} on {s['cell_m'] * 100:g} cm cells",
                 f"kept      {s['kept_cells']} of {s['cells']} cells = {s['area_m2']:.1f} m² "
                 f"({100 * s['area_fraction']:.1f} % of the area)"]
        for k, part in r["parts"].items():
            lines.append(f"  {k:<9} alone keeps {part['kept_cells']} cells ({100 * part['area_fraction']:.1f} %)")
        for name in ("train", "test"):
            t = s[name]
            if t["points"]:
                lines.append(f"{name:<9} GT inside {t['inside']} / {t['points']} = {100 * t['fraction_inside']:.1f} %"
                             + (f"; edge distance min {t['edge_distance_min_m']:.2f} m, p5 {t['edge_distance_p05_m']:.2f} m"
                                if t["edge_distance_min_m"] is not None else ""))
        if "density" in r["methods"]:
            lines.append(f"labels    {'TRAIN AND TEST (--use-test-labels)' if r['use_test_labels'] else 'train split only'}")
        elif "import" not in r["methods"]:
            lines.append("labels    none used to make the mask")
        if "import" in r["methods"]:
            src = r.get("imported", {})
            lines.append("imported  " + (f"an mvbench mask made by {src['method']!r}, use_test_labels "
                                         f"{src['use_test_labels']}" if src.get("method") else
                                         "a bare array: how it was made (and whether test labels were used) is unknown"))
        c = r.get("compare")
        if c:
            lines.append(f"compare   {c['path']}: IoU {c['iou']:.3f}; it keeps {c['stats']['kept_cells']} cells "
                         f"of {c['stats']['cell_m'] * 100:g} cm ({c['stats']['area_m2']:.1f} m²)")
            for name in ("train", "test"):
                t = c["stats"][name]
                if t["points"]:
                    lines.append(f"          {name} GT inside it {t['inside']} / {t['points']} = {100 * t['fraction_inside']:.1f} %"
                                 + (f"; edge distance min {t['edge_distance_min_m']:.2f} m" if t["edge_distance_min_m"] is not None else ""))
        return "\n".join(lines)


def generate_mask(ds, methods, cell: float = DEFAULTS.cell, min_views: int = DEFAULTS.min_views, roi=None,
                  roi_key: str = DEFAULTS.roi_key, margin: float = DEFAULTS.margin, radius: float = DEFAULTS.radius,
                  min_count: int = DEFAULTS.min_count, fill_holes: bool = DEFAULTS.fill_holes,
                  import_path=None, import_grid=None, import_transpose: bool = False,
                  import_threshold: float = DEFAULTS.import_threshold,
                  use_test_labels: bool = False, compare=None, compare_grid=None, command: str = "",
                  dataset_name: str | None = None, cameras=None) -> MaskResult:
    """Build a mask on ``ds`` (a loaded Dataset) with ``methods`` (intersection) and report on it.

    Test labels are used only for the report, never for the mask, unless ``use_test_labels``.
    With 'import' as the only method the output grid is the imported mask's own grid.
    ``cameras`` (coverage only; a list spec, :func:`mvbench.datasets.cameras.parse_camera_list`):
    the coverage of those cameras alone, recorded in the file's coverage parameters.
    """
    from mvbench.masks.maskfile import Mask
    methods = check_methods(methods)
    if cameras is not None and "coverage" not in methods:
        raise UsageError("--cameras chooses the cameras of --method coverage", hint="add --method coverage")
    n = check_numbers(ds.grid, margin, radius, min_count, import_threshold)
    margin, radius, min_count, import_threshold = n["margin"], n["radius"], n["min_count"], n["import_threshold"]
    train_xy = ds.ground_truth("train")[["x", "y"]].to_numpy()
    test_xy = ds.ground_truth("test")[["x", "y"]].to_numpy()
    ext = None
    if "import" in methods:
        if import_path is None:
            raise UsageError("--method import needs --import FILE")
        ext = load_external(import_path, import_grid, import_transpose, import_threshold)
    grid = ext[1] if methods == ["import"] else output_grid(ds.grid, cell)
    opts = dict(min_views=min_views, roi=roi, roi_key=roi_key, margin=margin, radius=radius, min_count=min_count,
                fill_holes=fill_holes, import_path=import_path, import_transpose=import_transpose,
                import_threshold=import_threshold, use_test_labels=use_test_labels, cameras=cameras)
    parts, params, inputs = _method_parts(ds, methods, grid, ext, opts)
    arr = np.ones((grid.nx, grid.ny), bool)
    for a in parts.values():
        arr &= a
    if not arr.any():
        kept = ", ".join(f"{k} keeps {int(a.sum())}" for k, a in parts.items())
        raise UsageError(f"the mask keeps no cell of the area ({kept}); an empty mask scores nothing",
                         hint="check the methods' options")
    name = dataset_name or get_kind(ds.kind).base
    meta = {"dataset": name, "method": "+".join(methods), "parameters": params, "command": command,
            "inputs": inputs, "use_test_labels": bool(use_test_labels and "density" in methods),
            "area_grid": ds.grid.to_dict(), "mvbench_version": _version()}
    mask = Mask(grid, arr, meta)
    report = {"dataset": name, "methods": methods, "use_test_labels": meta["use_test_labels"],
              "mask": mask_stats(arr, grid, ds.grid, train_xy, test_xy),
              "parts": {k: {"kept_cells": int(a.sum()), "area_fraction": round(float(a.sum()) * grid.cell ** 2 / ds.grid.area_m2, 6)}
                        for k, a in parts.items()}}
    if "import" in methods:
        report["imported"] = _imported_provenance(import_path)
        meta["use_test_labels"] = meta["use_test_labels"] or report["imported"].get("use_test_labels", False)
        report["use_test_labels"] = meta["use_test_labels"]
    cmp = None
    if compare is not None:
        report["compare"], cmp = _compare(compare, compare_grid, arr, grid, ds.grid, train_xy, test_xy)
    mask.meta["report"] = {k: v for k, v in report.items() if k not in ("dataset",)}
    return MaskResult(mask, parts, report, train_xy, test_xy, cmp)


def _method_parts(ds, methods: list[str], grid: GroundGrid, ext, o: dict):
    """Each method's own array on ``grid``, with the parameters and input hashes it records."""
    parts: dict[str, np.ndarray] = {}
    params: dict = {"cell_m": grid.cell}
    inputs: dict = {"import": file_hashes([o["import_path"]])} if "import" in methods else {}
    for m in methods:
        if m == "coverage":
            roi = o["roi"]
            rois = read_rois(roi, ds.cameras, o["roi_key"]) if roi else None
            idx = list(range(ds.n_views))
            if o["cameras"] is not None:
                from mvbench.datasets.cameras import parse_camera_list
                idx = list(parse_camera_list(o["cameras"], [c.name for c in ds.cameras]))
            cams = [ds.cameras[i] for i in idx]
            parts[m] = coverage_mask(cams, grid, o["min_views"], [rois[i] for i in idx] if rois else None)
            params["coverage"] = {"min_views": o["min_views"], "roi": str(roi) if roi else None,
                                  "roi_key": o["roi_key"] if roi else None,
                                  "distortion": [c.has_distortion for c in cams],
                                  **({"cameras": [c.name for c in cams], "camera_numbers": [i + 1 for i in idx],
                                      "of_cameras": ds.n_views} if o["cameras"] is not None else {})}
            inputs["calibrations"] = _calibration_hashes(ds)
            if roi:
                inputs["roi"] = file_hashes([roi])
        elif m == "margin":
            parts[m] = margin_mask(grid, o["margin"])
            params["margin"] = {"metres": o["margin"]}
        elif m == "density":
            split = "all" if o["use_test_labels"] else "train"
            xy = ds.ground_truth(split)[["x", "y"]].to_numpy()
            parts[m] = density_mask(xy, grid, o["radius"], o["min_count"], o["fill_holes"])
            frames = ds.split(split)
            params["density"] = {"split": split, "frames": [frames[0], frames[-1], len(frames)],
                                 "radius_m": o["radius"], "min_count": o["min_count"], "fill_holes": o["fill_holes"]}
            files = [_annotation_file(ds, f) for f in frames]
            inputs["annotations"] = {"split": split, "files": len(files), "sha256_of_file_hashes": combined_hash(files)}
        elif m == "import":
            parts[m] = resample(*ext, grid) if ext[1] != grid else ext[0]
            from mvbench.masks.maskfile import cited_file
            params["import"] = {**cited_file(o["import_path"]), "grid": ext[1].to_dict(),
                                "transpose": o["import_transpose"], "threshold": o["import_threshold"]}
    return parts, params, inputs


def _imported_provenance(import_path) -> dict:
    """How an imported .mask.json was made ({} for a bare array, whose making is unknown)."""
    from mvbench.masks.maskfile import load_mask
    if not str(import_path).endswith(".mask.json"):
        return {}
    src = load_mask(import_path).meta
    return {"method": src.get("method", ""), "use_test_labels": bool(src.get("use_test_labels", False)),
            "command": src.get("command", "")}


def _compare(compare, compare_grid, arr, grid, area, train_xy, test_xy):
    """(report entry, (array, grid, label)) of another mask against ``arr``."""
    from mvbench.masks.maskfile import cited_file, load_mask
    if str(compare).endswith(".mask.json"):
        cm = load_mask(compare)
        carr, cgrid = cm.array, cm.grid
    else:
        carr, cgrid = load_external(compare, compare_grid)
    entry = {**cited_file(compare), "iou": round(iou(arr, grid, carr, cgrid), 6),
             "stats": mask_stats(carr, cgrid, area, train_xy, test_xy)}
    return entry, (carr, cgrid, Path(compare).name)


def check_methods(methods) -> list[str]:
    out: list[str] = []
    for m in methods:
        for part in str(m).split(","):
            part = part.strip().lower()
            if not part:
                continue
            if part not in METHODS:
                raise UsageError(f"unknown mask method {part!r}", hint="use " + ", ".join(METHODS))
            if part not in out:
                out.append(part)
    if not out:
        raise UsageError("no mask method given", hint="--method coverage|margin|density|import (repeatable)")
    return out


def _annotation_file(ds, frame: int) -> Path:
    d = ds.root / "annotations_positions"
    p = d / get_kind(ds.kind).annotation_name(frame)
    if p.is_file():
        return p
    hits = [p for p in d.glob("*.json") if p.stem.isdigit() and int(p.stem) == frame]
    if not hits:
        raise DataError(f"no annotation file for frame {frame}", d)
    return hits[0]


def _calibration_hashes(ds) -> dict[str, str]:
    cal = ds.root / "calibrations"
    files = sorted(p for p in cal.rglob("*.xml"))
    return {str(p.relative_to(ds.root)): h for p, h in zip(files, file_hashes(files).values())}


def _version() -> str:
    from mvbench._version import __version__
    return __version__
