"""Reading detection files: text, CSV and mvbench JSON into a :class:`RawTable`, then to metres.

Every public reader returns a pandas DataFrame ``frame:int64, x, y`` (metres) + optional
``score``, ``id``; inside, the columns travel as a plain dict of numpy arrays (no pandas needed
for scoring).
"""
from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from mvbench.errors import FormatError, UsageError
from mvbench.evaluation.files.layouts import Layout, resolve_layout
from mvbench.evaluation.files.textparse import first_content_line, line_of_row, read_text_table
from mvbench.grid import GroundGrid


# ---------------------------------------------------------------------------------------------
# raw tables
# ---------------------------------------------------------------------------------------------
@dataclass
class RawTable:
    """The numbers of a detection file before any unit/axis/frame conversion.

    ``a``, ``b`` are the two coordinate columns in file order; ``rows`` maps row -> file line
    (1-based) when known (computed lazily on error otherwise).
    """

    path: str
    frame: np.ndarray
    a: np.ndarray
    b: np.ndarray
    score: np.ndarray | None = None
    id: np.ndarray | None = None
    unit: str | float | None = None     # unit declared by the file itself (json)
    notes: list[str] = field(default_factory=list)
    single_line: bool = False
    sequence: np.ndarray | None = None  # a collection's sequence of each row (str), CSV / JSON 'sequence'

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    def subset(self, rows: np.ndarray, path: str | None = None) -> "RawTable":
        """The rows ``rows`` (indices, file order kept) as a table of their own, named ``path``."""
        pick = lambda a: None if a is None else a[rows]        # noqa: E731
        return RawTable(path or self.path, self.frame[rows], self.a[rows], self.b[rows], pick(self.score),
                        pick(self.id), self.unit, list(self.notes), len(rows) == 1, pick(self.sequence))


def read_raw(path: str | Path, layout: Layout) -> RawTable:
    """Parse ``path`` as ``layout.kind``; errors name the file and the line."""
    from mvbench.fileio import check_readable

    p = check_readable(path, "detection file")        # a FIFO or device would block: refused
    if layout.kind == "text":
        raw = _read_text(p, layout)
    elif layout.kind == "csv":
        raw = _read_csv(p)
    elif layout.kind == "json":
        raw = _read_json(p)
    elif layout.kind == "nuscenes":
        from mvbench.evaluation.files.nuscenes_results import read_nuscenes
        raw = read_nuscenes(p)
    else:  # pragma: no cover - layouts are built from PRESETS
        raise UsageError(f"unknown layout kind {layout.kind!r}")
    _check_frames_column(raw, p, layout.kind)
    return raw


_CSV_COLS = ("frame", "x", "y", "score", "id")
#: the text column of a collection's prediction file: the sequence of each row
SEQUENCE = "sequence"


def _read_text(p: Path, layout: Layout) -> RawTable:
    from mvbench.evaluation.files.textparse import column_hint

    arr = read_text_table(p, layout)
    if arr.shape[0] == 0:
        return RawTable(str(p), np.zeros(0, np.int64), np.zeros(0), np.zeros(0),
                        None if layout.score_col is None else np.zeros(0))
    nc = arr.shape[1]
    if layout.ncols is not None and nc != layout.ncols:
        raise FormatError(f"{nc} columns per line, format {layout.name!r} expects {layout.ncols}",
                          p, 1, hint=column_hint(nc))
    if nc < 3:
        raise FormatError(f"{nc} columns per line, expected 'frame x y'", p, 1)
    sl = arr.shape[0] == 1
    score = None if layout.score_col is None else arr[:, layout.score_col]
    return RawTable(str(p), arr[:, layout.frame_col], arr[:, layout.coord_cols[0]],
                    arr[:, layout.coord_cols[1]], score, single_line=sl)


def _read_csv(p: Path) -> RawTable:
    from mvbench.evaluation.files.plain_csv import plain_csv_columns
    from mvbench.fileio import check_line_lengths, read_bytes

    data = read_bytes(p, "detection file")
    check_line_lengths(data, p, "a CSV row")
    plain = plain_csv_columns(data, (*_CSV_COLS, SEQUENCE), SEQUENCE)    # the plain form, without pandas
    if plain is not None:
        out, n = plain
        return RawTable(str(p), out["frame"], out["x"], out["y"], out.get("score"), out.get("id"),
                        unit="m", single_line=n == 1, sequence=out.get(SEQUENCE))
    return _read_csv_pandas(p, data)


def _read_csv_pandas(p: Path, data: bytes) -> RawTable:
    """:func:`_read_csv` of any CSV file through pandas (every error names the file and line)."""
    import io

    import pandas as pd

    from mvbench.evaluation.files.textparse import pandas_float_options

    try:
        with warnings.catch_warnings():          # a row longer than the header would lose fields
            warnings.simplefilter("error", pd.errors.ParserWarning)
            df = pd.read_csv(io.BytesIO(data), comment="#", skipinitialspace=True, index_col=False,
                             **pandas_float_options())
    except pd.errors.ParserWarning:
        line, n_head, n_row = _row_wider_than_header(data)
        raise FormatError(f"{n_row} fields where the header has {n_head}", p, line,
                          hint="the header must name every column: frame,x,y[,score][,id] (metres)") from None
    except pd.errors.EmptyDataError:
        raise FormatError("empty CSV: expected a header line 'frame,x,y[,score][,id]'", p) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as e:
        raise FormatError(f"cannot parse CSV: {e}", p) from None
    cols = [str(c).strip().lower() for c in df.columns]
    df.columns = cols
    unknown = [c for c in cols if c not in (*_CSV_COLS, SEQUENCE)]
    missing = [c for c in ("frame", "x", "y") if c not in cols]
    if missing or unknown:
        raise FormatError(f"CSV header {','.join(cols)!r}: "
                          + (f"missing {', '.join(missing)}" if missing else f"unknown {', '.join(unknown)}"),
                          p, first_content_line(p), hint="the header must be frame,x,y[,score][,id] (metres)")
    out = {}
    if SEQUENCE in cols:
        out[SEQUENCE] = _sequence_column(df[SEQUENCE].tolist(), p, csv_file=True)
    for c in cols:
        if c == SEQUENCE:
            continue
        if df[c].dtype == bool:
            raise FormatError(f"column {c}: booleans, expected numbers", p, line_of_row(p, 0, skip_header=True))
        col = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=np.float64)
        bad = ~np.isfinite(col)
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            raw = df[c].iloc[r]
            what = "missing value" if (isinstance(raw, float) and math.isnan(raw)) or raw is None or str(raw) == "nan" \
                else f"not a finite number: {raw!r}"
            raise FormatError(f"column {c}: {what}", p, line_of_row(p, r, skip_header=True))
        out[c] = col
    return RawTable(str(p), out["frame"], out["x"], out["y"], out.get("score"), out.get("id"),
                    unit="m", single_line=len(df) == 1, sequence=out.get(SEQUENCE))


def _sequence_column(values, p: Path, csv_file: bool) -> np.ndarray:
    """A ``sequence`` column as an array of non-empty strings (a collection's sequence paths),
    checked on its distinct values (one pass over the rows: pandas' factorize)."""
    import pandas as pd

    codes, uniques = pd.factorize(pd.Series(values, dtype=object), use_na_sentinel=True)
    bad = [k for k, v in enumerate(uniques) if not isinstance(v, str) or not v.strip()]
    if (codes < 0).any() or bad:
        rows = np.flatnonzero((codes < 0) | np.isin(codes, bad))
        i = int(rows[0])
        v = values[i]
        line = line_of_row(p, i, skip_header=True) if csv_file else f"record {i}"
        what = "missing" if v is None or (isinstance(v, float) and math.isnan(v)) or not str(v).strip() \
            else f"not a path: {v!r}"
        raise FormatError(f"column sequence: {what}", p, line,
                          hint="each row names its sequence as the split files do, e.g. DATASETS/scene5/config1/seq1")
    return np.asarray([u.strip() for u in uniques], dtype=object)[codes]


def _row_wider_than_header(data: bytes) -> tuple[int | None, int, int]:
    """(line, header fields, its fields) of the first CSV row with more fields than the header
    (comments and trailing empty fields left out); line None when none is found."""
    n_head = None
    for lineno, line in enumerate(data.split(b"\n"), 1):
        fields = line.split(b"#", 1)[0].strip().rstrip(b", ").split(b",")
        if fields == [b""]:
            continue
        if n_head is None:
            n_head = len(fields)
        elif len(fields) > n_head:
            return lineno, n_head, len(fields)
    return None, n_head or 0, 0


#: The versions of the ``mvbench_detections`` JSON schema this reader knows.
JSON_VERSIONS = (1,)
_JSON_HINT = 'expected {"mvbench_detections": 1, "unit": "m", "columns": {"frame": [...], "x": [...], "y": [...]}}'


def _read_json(p: Path) -> RawTable:
    doc = _load_json(p)
    unit = doc.get("unit", "m")
    cols = _json_columns(doc, p)
    out = {}
    n = None
    for c in _CSV_COLS:
        if c not in cols:
            continue
        col = _json_column(cols[c], c, p)
        if n is not None and col.shape[0] != n:
            raise FormatError(f"column {c!r} has {col.shape[0]} values, 'frame' has {n}", p, f"columns.{c}")
        n = col.shape[0]
        out[c] = col
    seq = None
    if SEQUENCE in cols:
        if not isinstance(cols[SEQUENCE], list):
            raise FormatError("column 'sequence' must be a flat list", p, "columns.sequence")
        seq = _sequence_column(cols[SEQUENCE], p, csv_file=False)
        if seq.shape[0] != n:
            raise FormatError(f"column 'sequence' has {seq.shape[0]} values, 'frame' has {n}", p, "columns.sequence")
    return RawTable(str(p), out["frame"], out["x"], out["y"], out.get("score"), out.get("id"), unit=unit,
                    single_line=n == 1, sequence=seq)


def _load_json(p: Path) -> dict:
    """The document of an mvbench detections JSON, its schema version checked."""
    from mvbench.fileio import read_json

    doc = read_json(p, "detection file", label="invalid JSON")
    if not isinstance(doc, dict) or "mvbench_detections" not in doc:
        nusc = isinstance(doc, dict) and "results" in doc
        raise FormatError("not an mvbench detections JSON (no 'mvbench_detections' key)", p,
                          hint="a nuScenes result file: --format nuscenes (metres) or nuscenes-cm" if nusc else _JSON_HINT)
    v = doc["mvbench_detections"]
    if type(v) is not int or v not in JSON_VERSIONS:
        raise FormatError(f"unknown mvbench_detections schema version {v!r}", p, "mvbench_detections",
                          hint="this mvbench reads version " + ", ".join(map(str, JSON_VERSIONS))
                          + "; a newer file needs a newer mvbench")
    return doc


def _json_columns(doc: dict, p: Path) -> dict:
    if "columns" in doc:
        cols = doc["columns"]
        if not isinstance(cols, dict):
            raise FormatError("'columns' must be an object of equal-length arrays", p)
    elif "detections" in doc:
        recs = doc["detections"]
        if not isinstance(recs, list):
            raise FormatError("'detections' must be a list of records", p)
        keys = [k for k in (*_CSV_COLS, SEQUENCE) if recs and isinstance(recs[0], dict) and k in recs[0]]
        try:
            cols = {k: [r[k] for r in recs] for k in keys} if recs else {"frame": [], "x": [], "y": []}
        except (KeyError, TypeError) as e:
            raise FormatError(f"detection record without field {e}", p, "detections") from None
    else:
        raise FormatError("needs 'columns' or 'detections'", p)
    missing = [c for c in ("frame", "x", "y") if c not in cols]
    if missing:
        raise FormatError(f"missing column(s) {', '.join(missing)}", p)
    return cols


def _json_column(values, c: str, p: Path) -> np.ndarray:
    """One JSON column as float64: numbers only (null -> NaN, refused below); no strings, no booleans."""
    if not isinstance(values, list):
        raise FormatError(f"column {c!r} must be a flat list", p, f"columns.{c}")
    for i, v in enumerate(values):
        if type(v) not in (int, float) and v is not None:
            what = ("a boolean" if isinstance(v, bool) else "a string" if isinstance(v, str)
                    else "a list" if isinstance(v, list) else f"a {type(v).__name__}")
            raise FormatError(f"column {c!r}: {what} ({json.dumps(v)[:40]}), expected a number", p, f"record {i}")
    try:
        col = np.asarray(values, dtype=np.float64)
    except OverflowError:
        i = next(i for i, v in enumerate(values) if type(v) is int and abs(v) > 1e308)
        raise FormatError(f"column {c!r}: number too large", p, f"record {i}") from None
    bad = ~np.isfinite(col)
    if bad.any():
        raise FormatError(f"column {c!r}: NaN/inf/null at record {int(np.flatnonzero(bad)[0])}", p,
                          f"record {int(np.flatnonzero(bad)[0])}")
    return col


#: Frame numbers at or above this are refused (float64 holds every integer below it exactly).
MAX_FRAME = 2 ** 53


def _check_frames_column(raw: RawTable, p: Path, kind: str) -> None:
    f = raw.frame
    if f.size == 0:
        raw.frame = f.astype(np.int64)
        return
    bad = (f < 0) | (f != np.floor(f)) | (f >= MAX_FRAME)
    if bad.any():
        r = int(np.flatnonzero(bad)[0])
        line = f"record {r}" if kind in ("json", "nuscenes") else line_of_row(p, r, skip_header=kind == "csv")
        if f[r] >= MAX_FRAME:
            raise FormatError(f"frame number {int(f[r])} is too large (out of range)", p, line,
                              hint=f"frame numbers run from 0 to {MAX_FRAME - 1} (2^53 - 1)")
        what = "negative" if f[r] < 0 else "non-integer"
        raise FormatError(f"{what} frame number {f[r]:g}", p, line,
                          hint="frames are the dataset's own non-negative integer frame numbers")
    raw.frame = f.astype(np.int64)


# ---------------------------------------------------------------------------------------------
# conversion to metres
# ---------------------------------------------------------------------------------------------
def to_metres(raw: RawTable, layout: Layout, grid: GroundGrid | None,
              split_frames: Sequence[int] | None = None):
    """Convert ``raw`` with ``layout`` to a DataFrame ``frame, x, y[, score][, id]`` in metres."""
    import pandas as pd

    return pd.DataFrame(to_table(raw, layout, grid, split_frames))


def to_table(raw: RawTable, layout: Layout, grid: GroundGrid | None,
             split_frames: Sequence[int] | None = None) -> dict[str, np.ndarray]:
    """Convert ``raw`` with ``layout`` to column arrays ``frame, x, y[, score][, id]`` (metres).

    The same columns as :func:`to_metres`'s DataFrame, as a plain dict of numpy arrays so that
    scoring needs no pandas; every internal function takes either (``np.asarray(t[col])``).
    """
    if layout.datasets and grid is not None and grid.name and grid.name not in layout.datasets:
        raise UsageError(f"format {layout.name!r} is defined for {', '.join(layout.datasets)} only, "
                         f"not {grid.name}", raw.path)
    u, v = (raw.a, raw.b) if layout.axes == "xy" else (raw.b, raw.a)
    unit = layout.unit
    if layout.kind in ("csv", "json") and unit == "m" and raw.unit not in (None, "m"):
        unit = raw.unit
    if unit == "grid" or isinstance(unit, float):
        cell = grid.cell if unit == "grid" and grid is not None else (0.025 if unit == "grid" else unit)
        if layout.origin is not None:
            x0, y0 = layout.origin
        elif grid is not None:
            x0, y0 = grid.origin
        else:
            x0, y0 = 0.0, 0.0
        x = x0 + layout.flip[0] * cell * u
        y = y0 + layout.flip[1] * cell * v
    elif unit == "cm":
        x, y = u / 100.0, v / 100.0
    elif unit == "m":
        x, y = u.astype(np.float64, copy=True), v.astype(np.float64, copy=True)
    else:
        raise UsageError(f"unknown unit {unit!r}", raw.path)
    frame = _convert_frames(raw, layout, split_frames)
    xy = np.empty((frame.shape[0], 2))          # x, y are the columns of one (n, 2) array: scoring
    xy[:, 0] = x                                # uses it as is, without a copy
    xy[:, 1] = y
    cols = {"frame": frame, "x": xy[:, 0], "y": xy[:, 1]}
    if raw.score is not None:
        cols["score"] = raw.score
    if raw.id is not None:
        cols["id"] = raw.id.astype(np.int64)
    return cols


def _convert_frames(raw: RawTable, layout: Layout, split_frames) -> np.ndarray:
    f = raw.frame
    if layout.frames == "as-is" or f.size == 0:
        return f
    if split_frames is None or len(split_frames) == 0:
        raise UsageError(f"--frames {layout.frames} needs the split's frame list", raw.path,
                         hint="pass --dataset NAME (or --root PATH) with --split")
    sf = np.asarray(sorted(split_frames), dtype=np.int64)
    if layout.frames == "split-index":
        bad = f >= sf.size
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            raise FormatError(f"frame index {f[r]} but the split has only {sf.size} frames (0..{sf.size - 1})",
                              raw.path, line_of_row(Path(raw.path), r) if Path(raw.path).suffix != ".json" else None,
                              hint="use --frames as-is if the file holds real frame numbers")
        return sf[f]
    out = f + sf[0]
    return out


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------
def read_detections(path: str | Path, format: str = "auto", grid: GroundGrid | None = None, *,
                    axes: str | None = None, unit: str | None = None, frames: str | None = None,
                    split_frames: Sequence[int] | None = None, origin: Sequence[float] | None = None,
                    score_column: int | None = None):
    """Read a detection (or ground-truth) file into a DataFrame in metres.

    ``format`` is 'auto', a native format ('mvdet', 'csv', 'json') or a preset from
    :data:`PRESETS`; ``axes``, ``unit``, ``frames`` and ``origin`` override the preset. ``grid``
    (default: none, i.e. 2.5 cm cells from (0, 0)) converts grid cells to metres;
    ``split_frames`` lists the split's frames for ``frames='split-index'|'split-offset'``.
    ``score_column`` (1-based) reads a whitespace text file's score column (CSV and JSON keep
    their ``score`` column by name). An empty file is valid and gives zero rows.
    """
    lay = resolve_layout(format, path, axes=axes, unit=unit, frames=frames, origin=origin,
                         score_column=score_column)
    return to_metres(read_raw(path, lay), lay, grid, split_frames)
