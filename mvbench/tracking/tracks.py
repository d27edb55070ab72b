"""The track table: ``frame:int64, id:int64, x, y`` (metres) + optional ``score``; one row per
id per frame.

:func:`track_table` is the one validation every reader and API entry goes through: integer
frames and ids, finite coordinates, no id twice in one frame (the error names the row's line).
It gives a :class:`TrackTable`, the numpy columns the readers, the checks and the scoring pass
around (no pandas: importing it would cost more than scoring 150 000 rows);
:func:`as_tracks` gives the same table as the pandas DataFrame the public functions return.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from mvbench.errors import FormatError

COLUMNS = ("frame", "id", "x", "y")
OPTIONAL = ("score",)
#: Frames and ids are integers 0 .. MAX_INTEGER (int64); float64 holds them exactly below 2^53 only.
MAX_INTEGER = 2 ** 63 - 1
_EXACT_FLOAT = 2 ** 53
_RANGE_HINT = "frames and ids are integers 0 .. 2^63 - 1"


def _where(lines: Sequence | None, row: int):
    """The file line (or record name) of table row ``row``; the row itself without a file."""
    return row if lines is None else lines[row]


def _integers(v: np.ndarray, name: str, path, lines) -> np.ndarray:
    if v.dtype == np.bool_:
        raise FormatError(f"column {name}: booleans are not {name} numbers", path, _where(lines, 0))
    if v.dtype.kind in "iu":
        big = v > MAX_INTEGER if v.dtype.kind == "u" else np.zeros(v.shape, bool)
        bad = big | (v < 0)
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            what = "is beyond 2^63 - 1" if big[r] else "is not a non-negative integer"
            raise FormatError(f"column {name}: {v[r]} {what}", path, _where(lines, r), hint=_RANGE_HINT)
        return v.astype(np.int64)
    f = np.asarray(v, dtype=np.float64)
    bad = ~np.isfinite(f) | (f != np.round(f)) | (f < 0) | (np.abs(f) >= _EXACT_FLOAT)
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        if np.isfinite(f[r]) and f[r] >= _EXACT_FLOAT:
            raise FormatError(f"column {name}: {v[r]!r} is 2^53 or more, which a float cannot hold exactly",
                              path, _where(lines, r), hint=f"give them as integers (int64): {_RANGE_HINT}")
        raise FormatError(f"column {name}: {v[r]!r} is not a non-negative integer", path, _where(lines, r),
                          hint=f"{name}s are non-negative integers")
    return f.astype(np.int64)


def exact_integers(values, name: str, path=None, lines: Sequence | None = None) -> np.ndarray:
    """An int64 column from Python numbers or decimal tokens, each read exactly (never through a
    float64, which rounds integers from 2^53 on); a FormatError names the first value that is
    not an integer in 0 .. 2^63 - 1."""
    from decimal import Decimal, InvalidOperation

    if all(type(v) is int for v in values):
        try:
            a = np.asarray(values, dtype=np.int64)
            return _integers(a, name, path, lines)
        except OverflowError:
            pass                                  # the loop below names the value
    out = np.empty(len(values), np.int64)
    for r, v in enumerate(values):
        try:
            d = v if type(v) is int else Decimal(v.strip() if isinstance(v, str) else v)
        except (InvalidOperation, TypeError, ValueError):
            d = None
        text = v.strip() if isinstance(v, str) else repr(v)
        if d is None or isinstance(v, bool) or (not isinstance(d, int) and not d.is_finite()) or d < 0:
            raise FormatError(f"column {name}: {text} is not a non-negative integer", path, _where(lines, r),
                              hint=f"{name}s are non-negative integers")
        if d > MAX_INTEGER:
            raise FormatError(f"column {name}: {text} is beyond 2^63 - 1", path, _where(lines, r), hint=_RANGE_HINT)
        if not isinstance(d, int) and d != d.to_integral_value():
            raise FormatError(f"column {name}: {text} is not a non-negative integer", path, _where(lines, r),
                              hint=f"{name}s are non-negative integers")
        out[r] = int(d)
    return out


def _float_array(a, name: str, path) -> np.ndarray:
    """``a`` as float64; an integer too large for a float is a FormatError, not an OverflowError."""
    try:
        return np.asarray(a, dtype=np.float64)
    except OverflowError:
        raise FormatError(f"column {name}: a number too large for a float", path) from None


def _floats(v: np.ndarray, name: str, path, lines) -> np.ndarray:
    if v.dtype == np.bool_:
        raise FormatError(f"column {name}: booleans are not coordinates", path, _where(lines, 0))
    f = np.asarray(v, dtype=np.float64)
    bad = ~np.isfinite(f)
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        raise FormatError(f"column {name}: {v[r]!r} is not a finite number", path, _where(lines, r))
    return f


class TrackTable:
    """A validated track table (made by :func:`track_table`): its columns (``columns``: frame,
    id, x, y[, score]) as numpy arrays, ``t["x"]``, ``len(t)`` rows, sorted by frame then id or,
    ``keep_order``, by frame in file order. ``take(rows)`` is a selection of its rows (still
    valid, in the same order); ``dataframe()`` the pandas DataFrame of :func:`as_tracks`. Its arrays
    are read-only: tables are shared, never changed in place."""

    __slots__ = ("_cols", "keep_order")

    def __init__(self, cols: dict, keep_order: bool):
        for v in cols.values():
            v.flags.writeable = False
        self._cols, self.keep_order = cols, keep_order

    @property
    def columns(self) -> list[str]:
        return list(self._cols)

    def __getitem__(self, name: str) -> np.ndarray:
        return self._cols[name]

    def __len__(self) -> int:
        return int(self._cols["frame"].size)

    def take(self, rows) -> "TrackTable":
        return TrackTable({c: v[rows] for c, v in self._cols.items()}, self.keep_order)

    def dataframe(self):
        import pandas as pd

        return pd.DataFrame(dict(self._cols))


def as_tracks(table, path=None, lines: Sequence | None = None, keep_order: bool = False):
    """:func:`track_table` as a pandas DataFrame (a fresh one, index 0 .. n - 1)."""
    return track_table(table, path, lines, keep_order).dataframe()


def track_table(table, path=None, lines: Sequence | None = None, keep_order: bool = False) -> TrackTable:
    """A validated :class:`TrackTable`, sorted by frame then id, from any table with the columns
    (a DataFrame, a dict of columns, a TrackTable: one already in the order asked for is
    returned as it is).

    ``keep_order``: sort by frame only, keeping the file's row order within a frame (what the
    field's scripts see; the compatibility mode needs it).

    ``path``/``lines`` name the file and each row's line in errors (``lines[row]``).
    Raises FormatError for a missing column, non-integer frame/id, NaN/inf, booleans, or the
    same id twice in one frame.
    """
    if isinstance(table, TrackTable) and table.keep_order == keep_order:
        return table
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
            raw[c] = exact_integers(a.tolist(), c, path, lines) if c in ("frame", "id") else _float_array(a, c, path)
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
    return TrackTable({c: v[order] for c, v in out.items()}, keep_order)

