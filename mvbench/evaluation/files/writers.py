"""Writing detection tables (metres) as the field's grid text, CSV or mvbench JSON."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.layouts import ALIASES
from mvbench.grid import GroundGrid

#: Coordinates within this many cells of an integer are snapped to it when converting to cells.
SNAP = 1e-6


def write_detections(df, path: str | Path, format: str = "csv", grid: GroundGrid | None = None,
                     force: bool = False, text_score: bool = False) -> Path:
    """Write ``df`` (frame, x, y in metres [, score][, id]) as 'csv', 'json' or 'mvdet' text.

    'mvdet' writes integer grid cells of ``grid`` (rounded to the nearest cell; raises when a
    point is more than 1e-6 cells off a cell and would be moved); ``text_score`` adds the
    score as a 4th column (``frame gx gy score``: ``mvbench eval --score-column 4`` reads it).
    """
    from mvbench.fileio import atomic_open

    fmt = ALIASES.get(format.lower(), format.lower())
    frame = np.asarray(df["frame"], dtype=np.int64)
    x = np.asarray(df["x"], dtype=np.float64)
    y = np.asarray(df["y"], dtype=np.float64)
    extra = [c for c in ("score", "id") if c in getattr(df, "columns", ())]
    if fmt == "mvdet":
        if grid is None:
            raise UsageError("writing the field's grid format needs a grid (e.g. WILDTRACK_GRID)")
        c = grid.xy_to_cell(np.stack([x, y], -1), rounding=False)
        r = np.rint(c)
        if np.abs(c - r).max(initial=0) > SNAP:
            raise UsageError("points are not on grid cells; the field format would move them",
                             path, hint="write csv or json instead, which keep metres")
        r = r.astype(np.int64)
        cols = [frame.tolist(), r[:, 0].tolist(), r[:, 1].tolist()]
        if text_score:
            cols.append([repr(float(v)) for v in np.asarray(df["score"], np.float64)])
        with atomic_open(path, "w", force) as f:
            f.write("".join(" ".join(map(str, row)) + "\n" for row in zip(*cols)))
    elif fmt == "csv":
        cols = [frame, x, y] + [np.asarray(df[c]) for c in extra]
        with atomic_open(path, "w", force) as f:
            f.write(",".join(["frame", "x", "y", *extra]) + "\n")
            for row in zip(*[c.tolist() for c in cols]):
                f.write(",".join(repr(v) if isinstance(v, float) else str(v) for v in row) + "\n")
    elif fmt == "json":
        cols = {"frame": frame.tolist(), "x": x.tolist(), "y": y.tolist()}
        for c in extra:
            cols[c] = np.asarray(df[c]).tolist()
        with atomic_open(path, "w", force) as f:
            json.dump({"mvbench_detections": 1, "unit": "m", "columns": cols}, f)
            f.write("\n")
    else:
        raise UsageError(f"cannot write format {format!r}", hint="use csv, json or mvdet")
    return Path(path)
