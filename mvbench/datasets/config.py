"""A dataset folder's ``config.json`` (GMVD writes one per sequence): its grid, cameras, frames.

The file gives ``grid_shape`` [R, C], ``grid_cell`` and ``origin`` in a unit it does not name,
and optionally ``num_cam``, ``img_shape`` [H, W], ``num_frames`` and ``region_size`` (metres,
in grid_shape's order); mvbench's own optional ``unit`` and ``frame_rate`` (frames per second of
the frame numbers) serve a rig of your own. The unit is decided by :func:`_decide_unit` (docs/datasets.md, "config.json");
which entry of grid_shape counts cells along world X is the layout family's
(``DatasetKind.config_x_axis``). Every contradiction with the folder is a DataError naming the file.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mvbench.errors import DataError, shortened
from mvbench.grid import GroundGrid
from mvbench.datasets.annotations import load_json
from mvbench.datasets.kinds import get_kind

CONFIG_FILE = "config.json"
#: file units per metre of each unit a config.json may be written in
UNITS = {"m": 1.0, "cm": 100.0}
_UNIT_NAMES = {"m": "m", "metre": "m", "metres": "m", "meter": "m", "meters": "m",
               "cm": "cm", "centimetre": "cm", "centimetres": "cm", "centimeter": "cm", "centimeters": "cm"}
#: a pedestrian grid's cell, in metres, lies in this range (1 mm .. 1 m)
PLAUSIBLE_CELL_M = (0.001, 1.0)
#: the cameras' median distance from the area's centre, in area diagonals, lies in this range
#: (Wildtrack 0.41, MultiviewX 0.38; a unit off by 100 gives ~0.004 or ~40)
PLAUSIBLE_CAMERA_DISTANCE = (0.02, 20.0)


@dataclass(frozen=True)
class RigConfig:
    """What a config.json says, checked and in metres: ``grid`` (GroundGrid), the file's
    ``grid_shape`` [R, C] as written, ``unit`` ('m' / 'cm') and the rule that decided it."""

    path: Path
    grid: GroundGrid
    grid_shape: tuple[int, int]
    x_axis: int
    unit: str
    unit_rule: str
    num_cam: int | None
    num_frames: int | None
    image_size: tuple[int, int] | None
    dataset: str | None
    camera_distance: float | None = None
    #: frames per second of the frame numbers (mvbench's own field; None: the layout family's)
    frame_rate: float | None = None

    def summary(self) -> dict:
        """The resolved values, as `mvbench info` prints them (metres)."""
        r = "R" if self.x_axis == 0 else "C"
        return {"path": str(self.path), "dataset": self.dataset, "grid_shape": list(self.grid_shape),
                "position_id": f"x = pos % {r} = pos % {self.grid.nx}, y = pos // {self.grid.nx}",
                "unit": self.unit, "unit_rule": self.unit_rule, "num_cam": self.num_cam,
                "num_frames": self.num_frames,
                "image_size": list(self.image_size) if self.image_size else None, "frame_rate": self.frame_rate,
                "camera_distance_diagonals": None if self.camera_distance is None else round(self.camera_distance, 3)}


def read_config(root: Path, kind: str) -> RigConfig | None:
    """``root``/config.json read for a folder of ``kind``'s layout family (None without one)."""
    path = Path(root) / CONFIG_FILE
    if not os.path.lexists(path):
        return None
    doc = load_json(path)
    if not isinstance(doc, dict):
        raise DataError("expected a JSON object (grid_shape, grid_cell, origin, ...)", path)
    k = get_kind(kind)
    shape = _pair(doc, "grid_shape", path, integer=True, required=True)
    cell = _number(doc, "grid_cell", path)
    origin = _pair(doc, "origin", path, integer=False, required=True)
    unit, rule = _decide_unit(doc, path, k, shape, cell)
    per = UNITS[unit]
    nx, ny = (shape[0], shape[1]) if k.config_x_axis == 0 else (shape[1], shape[0])
    # dividing (not multiplying by 0.01) gives the float of the metre value: 2.5 / 100 == 0.025
    grid = GroundGrid((origin[0] / per, origin[1] / per), cell / per, (nx, ny), "config.json")
    if grid.origin == k.grid.origin and grid.cell == k.grid.cell and grid.shape == k.grid.shape:
        grid = k.grid
    img = _pair(doc, "img_shape", path, integer=True, required=False)
    dataset = doc.get("Dataset")
    return RigConfig(path, grid, tuple(shape), k.config_x_axis, unit, rule,
                     _count(doc, "num_cam", path), _count(doc, "num_frames", path),
                     None if img is None else (img[1], img[0]), None if dataset is None else str(dataset),
                     frame_rate=_frame_rate(doc, path))


#: the largest value each integer field may hold: far beyond any rig (a million 2.5 cm cells is
#: 25 km), small enough that no array or float built from it overflows
MOST = {"grid_shape": 10 ** 6, "img_shape": 10 ** 5, "num_cam": 10 ** 4, "num_frames": 10 ** 9}


def _is_number(v, integer: bool, most: int | None = None) -> bool:
    """A JSON number (not a boolean): a positive integer (at most ``most``) when ``integer``, else
    any finite one."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    if integer:
        return isinstance(v, int) and 0 < v <= (most or v)
    return math.isfinite(v)


def _pair(doc: dict, key: str, path: Path, integer: bool, required: bool):
    """A two-entry list: positive integers (grid_shape, img_shape) or finite numbers (origin)."""
    v = doc.get(key)
    if v is None:
        if required:
            raise DataError(f"no {key!r}", path, hint="config.json needs grid_shape [R, C], grid_cell and origin [x0, y0]")
        return None
    what = f"positive integers up to {MOST[key]:,}" if integer else "finite numbers"
    if not isinstance(v, list) or len(v) != 2 or not all(_is_number(x, integer, MOST.get(key)) for x in v):
        raise DataError(f"{key} must be a list of two {what}, got {shortened(repr(v), 80)}", path)
    return [int(x) for x in v] if integer else [float(x) for x in v]


def _number(doc: dict, key: str, path: Path) -> float:
    """A finite positive number (grid_cell)."""
    v = doc.get(key)
    if v is None:
        raise DataError(f"no {key!r}", path, hint="config.json needs grid_shape [R, C], grid_cell and origin [x0, y0]")
    if not _is_number(v, integer=False) or v <= 0:
        raise DataError(f"{key} must be a finite positive number, got {v!r}", path)
    return float(v)


def _count(doc: dict, key: str, path: Path) -> int | None:
    """A positive integer when present (num_cam, num_frames)."""
    v = doc.get(key)
    if v is None:
        return None
    if not _is_number(v, integer=True, most=MOST[key]):
        raise DataError(f"{key} must be a positive integer up to {MOST[key]:,}, got {shortened(repr(v), 80)}", path)
    return int(v)


#: the frame rates a config.json may give (frames per second): the range `mvbench track --fps` takes
FRAME_RATES = (1e-3, 1e4)


def _frame_rate(doc: dict, path: Path) -> float | None:
    """``frame_rate`` (frames per second of the frame numbers) when present: a number in FRAME_RATES."""
    v = doc.get("frame_rate")
    if v is None:
        return None
    lo, hi = FRAME_RATES
    if not _is_number(v, integer=False) or not lo <= v <= hi:
        raise DataError(f"frame_rate must be a number of frames per second from {lo:g} to {hi:g}, got {v!r}", path)
    return float(v)


def _region_agrees(region, shape, cell: float, unit: str) -> bool:
    want = [n * cell / UNITS[unit] for n in shape]
    return all(math.isclose(r, w, rel_tol=1e-3) for r, w in zip(region, want))


def _decide_unit(doc: dict, path: Path, k, shape, cell: float) -> tuple[str, str]:
    """('m' | 'cm', the rule's outcome in words); a DataError when the numbers decide nothing
    or contradict each other. Order: a written "unit"; else the units in which grid_cell is a
    plausible cell (1 mm .. 1 m); region_size (metres) keeps those it agrees with; a tie goes to
    the layout family's convention (GMVD: Wildtrack cm, every other layout metres)."""
    written = doc.get("unit")
    if written is not None:
        u = _UNIT_NAMES.get(written.strip().lower()) if isinstance(written, str) else None
        if u is None:
            raise DataError(f"unknown unit {written!r}", path, hint='write "m" or "cm", or leave "unit" out')
        candidates, why = [u], f'written "unit": "{written}"'
    else:
        lo, hi = PLAUSIBLE_CELL_M
        candidates = [u for u, per in UNITS.items() if lo <= cell / per <= hi]
        if not candidates:
            raise DataError(f"grid_cell {cell:g} is a plausible cell (1 mm .. 1 m) in neither metres nor centimetres",
                            path, hint='write "unit": "m" or "cm"')
        why = (f"grid_cell {cell:g} is a plausible cell only in {_word(candidates[0])}" if len(candidates) == 1
               else f"grid_cell {cell:g} is plausible in metres and centimetres")
    region = _pair(doc, "region_size", path, integer=False, required=False)
    if region is not None:
        if not all(r > 0 for r in region):
            raise DataError(f"region_size must be positive, got {region}", path)
        agree = [u for u in candidates if _region_agrees(region, shape, cell, u)]
        if not agree:
            raise DataError(f"contradictory unit: region_size {_fmt(region)} m is not grid_shape {list(shape)} x "
                            f"grid_cell {cell:g} in {' or '.join(_word(u) for u in candidates)}", path,
                            hint='fix region_size or write "unit"')
        candidates, why = agree, why + f"; region_size {_fmt(region)} m agrees"
    if len(candidates) > 1:
        u = k.config_unit
        return u, why + f"; the {k.base} layout's convention decides: {_word(u)}"
    return candidates[0], why


def _word(unit: str) -> str:
    return {"m": "metres", "cm": "centimetres"}[unit]


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:g}" for x in v) + "]"


def check_cameras(cfg: RigConfig, camera_names: list[str]) -> None:
    """num_cam against the calibration files (calibrations/extrinsic/extr_*.xml)."""
    if cfg.num_cam is not None and cfg.num_cam != len(camera_names):
        raise DataError(f"num_cam {cfg.num_cam} but calibrations/extrinsic has {len(camera_names)} cameras "
                        f"({', '.join(camera_names)})", cfg.path, hint="fix num_cam or the calibration files")


def check_scale(cfg: RigConfig, centres) -> RigConfig:
    """The grid's size in metres against the cameras' (their centres, metres, from the
    calibration): a unit or cell off by a factor 100 puts them absurdly far or near."""
    x0, x1, y0, y1 = cfg.grid.extent
    diag = math.hypot(x1 - x0, y1 - y0)
    mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    d = sorted(float(np.linalg.norm(np.asarray(c) - mid)) for c in centres)
    # the median by hand: np.median imports numpy.ma (60 ms of every load), statistics 8 ms
    dist = (d[len(d) // 2] if len(d) % 2 else (d[len(d) // 2 - 1] + d[len(d) // 2]) / 2) if d else 0.0
    ratio = dist / diag
    lo, hi = PLAUSIBLE_CAMERA_DISTANCE
    if not lo <= ratio <= hi:
        raise DataError(f"the grid ({x1 - x0:g} x {y1 - y0:g} m, unit {cfg.unit}: {cfg.unit_rule}) does not fit the "
                        f"cameras: their median distance from its centre, {dist:.3g} m, is {ratio:.3g} area diagonals "
                        f"(expected {lo:g} .. {hi:g})", cfg.path, hint='check grid_cell, origin and the unit (write "unit")')
    from dataclasses import replace
    return replace(cfg, camera_distance=ratio)


def check_annotations(cfg: RigConfig, annotations: dict, files: dict) -> None:
    """The grid holds every annotated positionID, and num_frames every annotated frame."""
    top = max(((int(a.pids.max()), f) for f, a in annotations.items() if len(a.pids)), default=None)
    if top is not None and top[0] >= cfg.grid.size:
        pid, f = top
        raise DataError(f"grid_shape {list(cfg.grid_shape)} has {cfg.grid.size} cells, but {files[f].name} holds "
                        f"positionID {pid}", cfg.path, hint="the grid is too small for the annotations")
    if cfg.num_frames is not None and annotations and max(annotations) >= cfg.num_frames:
        f = max(annotations)
        raise DataError(f"num_frames {cfg.num_frames} (frames 0..{cfg.num_frames - 1}), but {files[f].name} annotates "
                        f"frame {f}", cfg.path)


def check_image_sizes(cfg: RigConfig, sizes: dict) -> None:
    """img_shape [H, W] against the images on disk (their headers)."""
    if cfg.image_size is None:
        return
    bad = {n: s for n, s in sizes.items() if tuple(s) != cfg.image_size}
    if bad:
        n, s = next(iter(bad.items()))
        raise DataError(f"img_shape [{cfg.image_size[1]}, {cfg.image_size[0]}] (H, W) but camera {n}'s images are "
                        f"{s[0]}x{s[1]}", cfg.path)
