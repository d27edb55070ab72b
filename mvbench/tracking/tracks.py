"""The track table: ``frame:int64, id:int64, x, y`` (metres) + optional ``score``; one row per
id per frame.

:func:`as_tracks` is the one validation every reader and API entry goes through: integer
frames and ids, finite coordinates, no id twice in one frame (the error names the row's line).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from mvbench.errors import FormatError

COLUMNS = ("frame", "id", "x", "y")
OPTIONAL = ("score",)


def _where(lines: Sequence | None, row: int):
    """The file line (or record name) of table row ``row``; the row itself without a file."""
    return row if lines is None else lines[row]


def _integers(v: np.ndarray, name: str, path, lines) -> np.ndarray:
    if v.dtype == np.bool_:
        raise FormatError(f"column {name}: booleans are not {name} numbers", path, _where(lines, 0))
    f = np.asarray(v, dtype=np.float64)
    bad = ~np.isfinite(f) | (f != np.round(f)) | (f < 0) | (np.abs(f) > 2 ** 53)
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        if f[r] > 2 ** 53:
            raise FormatError(f"column {name}: {int(f[r])} is out of range", path, _where(lines, r),
                              hint=f"{name}s run from 0 to {2 ** 53} (2^53)")
        raise FormatError(f"column {name}: {v[r]!r} is not a non-negative integer", path, _where(lines, r),
                          hint=f"{name}s are non-negative integers")
    return f.astype(np.int64)


def _floats(v: np.ndarray, name: str, path, lines) -> np.ndarray:
    if v.dtype == np.bool_:
        raise FormatError(f"column {name}: booleans are not coordinates", path, _where(lines, 0))
    f = np.asarray(v, dtype=np.float64)
    bad = ~np.isfinite(f)
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        raise FormatError(f"column {name}: {v[r]!r} is not a finite number", path, _where(lines, r))
    return f


def as_tracks(table, path=None, lines: Sequence | None = None, keep_order: bool = False):
    """A validated track DataFrame, sorted by frame then id, from any table with the columns.

    ``keep_order``: sort by frame only, keeping the file's row order within a frame (what the
    field's scripts see; the compatibility mode needs it).

    ``path``/``lines`` name the file and each row's line in errors (``lines[row]``).
    Raises FormatError for a missing column, non-integer frame/id, NaN/inf, booleans, or the
    same id twice in one frame.
    """
    import pandas as pd

    cols = list(getattr(table, "columns", table.keys() if hasattr(table, "keys") else ()))
    missing = [c for c in COLUMNS if c not in cols]
    if missing:
        raise FormatError(f"track table lacks column(s) {', '.join(missing)}", path,
                          hint="tracks need frame, id, x, y (metres) [, score]")
    raw = {c: np.asarray(table[c]) for c in (*COLUMNS, *OPTIONAL) if c in cols}
    for c, a in raw.items():
        if a.dtype.kind not in "biuf":
            bad = [k for k, v in enumerate(a.tolist()) if isinstance(v, (str, bytes, bool)) or v is None]
            if bad or a.dtype.kind not in "O":
                r = bad[0] if bad else 0
                raise FormatError(f"column {c}: {a[r]!r} is not a number", path, _where(lines, r))
            raw[c] = a.astype(np.float64)
    out = {"frame": _integers(raw["frame"], "frame", path, lines),
           "id": _integers(raw["id"], "id", path, lines)}
    for c in ("x", "y", *OPTIONAL):
        if c in raw:
            out[c] = _floats(raw[c], c, path, lines)
    order = np.lexsort((out["id"], out["frame"]))
    fr, ids = out["frame"][order], out["id"][order]
    dup = np.flatnonzero((fr[1:] == fr[:-1]) & (ids[1:] == ids[:-1]))
    if dup.size:
        a, b = sorted((int(order[dup[0]]), int(order[dup[0] + 1])))
        raise FormatError(f"id {ids[dup[0]]} appears twice in frame {fr[dup[0]]} (also at {_where(lines, a)})",
                          path, _where(lines, b), hint="a track has one position per frame")
    if keep_order:
        order = np.argsort(out["frame"], kind="stable")
    return pd.DataFrame({c: v[order] for c, v in out.items()}).reset_index(drop=True)


def empty_tracks(score: bool = False):
    """A track table with no rows."""
    import pandas as pd

    cols = {"frame": np.zeros(0, np.int64), "id": np.zeros(0, np.int64), "x": np.zeros(0), "y": np.zeros(0)}
    if score:
        cols["score"] = np.zeros(0)
    return pd.DataFrame(cols)
