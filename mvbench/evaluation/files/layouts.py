"""Layouts of detection files: how a file's numbers map to (frame, x, y) in metres.

A :class:`Layout` names the columns, axis order, unit, origin, flips and frame numbering; the
named :data:`PRESETS` (and :data:`ALIASES`) cover the published methods' files. Nothing is
guessed silently: 'auto' only tells the three native formats apart by content.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

from mvbench.errors import UsageError


# ---------------------------------------------------------------------------------------------
# layouts
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Layout:
    """How the numbers of one detection file map to (frame, x, y) in metres.

    ``kind``: 'text' (whitespace columns, no header), 'csv' (header ``frame,x,y[,score][,id]``)
    or 'json' (mvbench JSON). For text, ``ncols`` is the required column count and
    ``frame_col``/``coord_cols`` pick the columns. ``axes='yx'`` means the first coordinate
    column is world Y. ``unit``: 'grid' (the dataset's 2.5 cm cells from its origin), 'cm', 'm',
    or a float = cell size in metres (cells counted from ``origin``, default the dataset's).
    ``flip``: per-axis sign of the cell count (MVAug counts X cells backwards from its origin).
    ``frames``: 'as-is', 'split-index' (0-based index into the split) or 'split-offset'
    (frame − first split frame, e.g. MVAug's 0..195 for Wildtrack 1800..1995).
    """

    name: str = "mvdet"
    kind: str = "text"
    ncols: int | None = 3
    frame_col: int = 0
    coord_cols: tuple[int, int] = (1, 2)
    axes: str = "xy"
    unit: str | float = "grid"
    origin: tuple[float, float] | None = None
    flip: tuple[int, int] = (1, 1)
    frames: str = "as-is"
    score_col: int | None = None            # text: 0-based column of a score (``--score-column`` N is 1-based)
    datasets: tuple[str, ...] = ()          # non-empty: preset only valid for these kinds
    description: str = ""
    brief: str = ""                          # the few words of ``mvbench eval --help``

    def describe(self) -> str:
        """Short human-readable form, e.g. ``text frame gy gx, grid cells, frames as-is``."""
        if self.kind != "text":
            return f"{self.kind}, unit {self.unit_str()}, frames {self.frames}"
        a, b = ("gx", "gy") if self.axes == "xy" else ("gy", "gx")
        return (f"text '{' '.join(self._colnames(a, b))}', unit {self.unit_str()}, "
                f"frames {self.frames}")

    def _colnames(self, a: str, b: str) -> list[str]:
        names = ["-"] * (self.ncols or 3)
        names[self.frame_col] = "frame"
        names[self.coord_cols[0]] = a
        names[self.coord_cols[1]] = b
        if self.score_col is not None:
            names[self.score_col] = "score"
        return names

    def unit_str(self) -> str:
        return f"cell={self.unit:g}" if isinstance(self.unit, float) else str(self.unit)


PRESETS: dict[str, Layout] = {
    "mvdet": Layout("mvdet", brief="field 'frame gx gy', 2.5 cm cells", description="hou-yz/MVDet field format: 'frame gx gy', 2.5 cm grid "
                    "cells (also MVDeTr, SHOT, 3DROM, GMVD and the pedtr fork)"),
    "mvchm": Layout("mvchm", axes="yx", brief="'frame gy gx'", description="Jiahao-Ma/MvCHM all_res.txt / all_test_gt.txt: "
                    "'frame gy gx' (swapped axes), 2.5 cm grid cells"),
    "mvrpn": Layout("mvrpn", axes="yx", brief="'frame gy gx'", description="ZichengDuan/mvRPN-det all_res.txt: 'frame gy gx' "
                    "(swapped axes), 2.5 cm grid cells"),
    "mvrpn-gt": Layout("mvrpn-gt", ncols=4, frame_col=0, coord_cols=(2, 3), frames="split-index",
                       brief="'idx pid gx gy', split index",
                       description="mvRPN-det gtall.txt: 'idx pid gx gy' as floats, idx = 0-based "
                       "index into the test split"),
    "mvaug": Layout("mvaug", unit=0.2, origin=(10.4, -9.4), flip=(-1, 1), frames="split-offset",
                    datasets=("wildtrack", "wildtrack+"), brief="MVAug 20 cm flipped-x plane, frames 0..195",
                    description="cvlab-epfl/MVAug detection_results: 'frame u v' on its 20 cm ground "
                    "plane (X = 10.4 m - 0.2 u, Y = 0.2 v - 9.4 m), frames 0..195 = Wildtrack "
                    "1800..1995"),
    "csv": Layout("csv", kind="csv", ncols=None, unit="m", brief="metres",
                  description="CSV with header frame,x,y[,score][,id]; x, y in metres"),
    "json": Layout("json", kind="json", ncols=None, unit="m",
                   description="mvbench JSON: {\"mvbench_detections\": 1, \"unit\": \"m\", \"columns\": "
                   "{\"frame\": [...], \"x\": [...], \"y\": [...]}}"),
    "nuscenes": Layout("nuscenes", kind="nuscenes", ncols=None, unit="m", brief="nuScenes result JSON, metres",
                       description="nuScenes detection result JSON ({\"results\": {\"<frame>\": [{\"translation\": "
                       "[x, y, z], \"detection_score\": s}]}}), x, y in metres: EarlyBird's MultiviewX "
                       "mAP_pred.json / mAP_gt.json"),
    "nuscenes-cm": Layout("nuscenes-cm", kind="nuscenes", ncols=None, unit="cm", brief="the same in centimetres",
                          description="the same in centimetres: EarlyBird's Wildtrack mAP_pred.json / mAP_gt.json "
                          "(its x, y lack Wildtrack's origin: score them against its own mAP_gt.json, --no-check)"),
}
#: Other names people use for the same layouts.
ALIASES = {"field": "mvdet", "text": "mvdet", "txt": "mvdet", "mvdetr": "mvdet", "shot": "mvdet",
           "pedtr": "mvdet", "3drom": "mvdet", "gmvd": "mvdet"}


def parse_unit(text: str) -> str | float:
    """'grid' | 'cm' | 'm' | 'cell=<metres>' -> unit value of :class:`Layout`."""
    t = text.strip().lower()
    if t in ("grid", "cm", "m"):
        return t
    m = re.fullmatch(r"cell=([0-9.eE+-]+)", t)
    if m:
        try:
            v = float(m.group(1))
        except ValueError:
            v = float("nan")
        if math.isfinite(v) and v > 0:
            return v
    raise UsageError(f"bad --unit {text!r}", hint="use grid, cm, m or cell=<metres>, e.g. cell=0.1")


def resolve_layout(fmt: str = "auto", path: str | Path | None = None, *, axes: str | None = None,
                   unit: str | float | None = None, frames: str | None = None,
                   origin: Sequence[float] | None = None, score_column: int | None = None) -> Layout:
    """The layout for ``fmt`` (preset name, 'auto', 'mvdet', 'csv', 'json') with overrides.

    ``score_column`` N (1 = the first column) reads column N of a whitespace text file as the
    score (e.g. 4 for the field's ``frame gx gy score``); CSV and JSON files keep their
    ``score`` column by name and ignore it.

    'auto' picks by content only between the three native formats: '.json' -> json, '.csv' or a
    first line starting with 'frame' -> csv, else the field's text format. It never guesses axes,
    units or frame numbering; those come from a preset or from ``axes``/``unit``/``frames``.
    """
    key = (fmt or "auto").lower()
    key = ALIASES.get(key, key)
    if key == "auto":
        key = _sniff(path) if path is not None else "mvdet"
    if key not in PRESETS:
        raise UsageError(f"unknown format {fmt!r}",
                         hint="use auto, " + ", ".join(sorted(PRESETS)) + " (see mvbench eval --help)")
    lay = PRESETS[key]
    changes = {}
    if axes is not None:
        if axes not in ("xy", "yx"):
            raise UsageError(f"bad --axes {axes!r}", hint="use xy or yx")
        changes["axes"] = axes
    if unit is not None:
        changes["unit"] = parse_unit(unit) if isinstance(unit, str) else float(unit)
    if frames is not None:
        if frames not in ("as-is", "split-index", "split-offset"):
            raise UsageError(f"bad --frames {frames!r}", hint="use as-is, split-index or split-offset")
        changes["frames"] = frames
    if origin is not None:
        changes["origin"] = (float(origin[0]), float(origin[1]))
    if score_column is not None and lay.kind == "text":      # CSV / JSON name their 'score' column
        changes.update(_score_changes(lay, score_column))
    return replace(lay, **changes) if changes else lay


def _score_changes(lay: Layout, n) -> dict:
    """The layout fields of ``--score-column N`` (1-based): the column count grows to hold it."""
    if isinstance(n, bool) or not isinstance(n, int) and not (isinstance(n, str) and n.strip().isdigit()):
        raise UsageError(f"bad --score-column {n!r}", hint="a column number, 1 = the first (e.g. 4 for 'frame gx gy score')")
    col = int(n) - 1
    if col < 0 or col in (lay.frame_col, *lay.coord_cols):
        raise UsageError(f"--score-column {n}: column {n} is "
                         + ("not a column" if col < 0 else "the frame or a coordinate") + f" of format {lay.name!r}",
                         hint="columns count from 1, e.g. 4 for 'frame gx gy score'")
    return {"score_col": col, "ncols": max(lay.ncols or 0, col + 1)}


def _sniff(path) -> str:
    p = Path(path)
    if p.suffix.lower() == ".json":
        return "json"
    if p.suffix.lower() == ".csv":
        return "csv"
    try:
        with open(p, "rb") as f:
            head = f.read(256).lstrip()
    except OSError:
        return "mvdet"
    return "csv" if head[:5].lower() == b"frame" else "mvdet"




#: What 'auto' does, in the words of ``mvbench eval --help``.
AUTO_HELP = "auto (by content: .json, .csv / 'frame' header, else field text)"


def presets_help(brief: bool = False) -> str:
    """The formats, for --help (``brief``: one line, as ``mvbench eval --format`` lists them) and docs
    (one line per preset with its full description)."""
    if not brief:
        return "\n".join(f"{n}: {p.description}" for n, p in PRESETS.items())
    parts = [AUTO_HELP]
    for n, p in PRESETS.items():
        aliases = [a for a, t in ALIASES.items() if t == n]
        words = "; ".join(w for w in (p.brief, "aliases " + ", ".join(aliases) if aliases else "") if w)
        parts.append(f"{n} ({words})" if words else n)
    return ", ".join(parts)
