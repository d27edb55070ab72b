"""Track files in and out: CSV ``frame,id,x,y[,score]`` (metres), mvbench JSON, and the field's
BEV MOT text in grid cells.

- ``csv``: a header line naming the columns, then one row per id per frame, metres.
- ``json``: ``{"mvbench_tracks": 1, "tracks": [{"frame", "id", "x", "y"[, "score"]}, ...]}``, metres.
- ``earlybird``: ``frame,id,-1,-1,-1,-1,score,x,y,-1`` with x, y in the dataset's grid cells
  (2.5 cm), as EarlyBird writes ``mota_pred.txt`` / ``mota_gt.txt`` (``np.savetxt('%f')``).
- ``tracktacular``: the same with a leading sequence column.
- scored against a collection (``--root COLLECTION``), a CSV may lead with a ``sequence`` column
  (``sequence,frame,id,x,y[,score]``) and a JSON record may hold a ``sequence`` field: the
  sequence's path as the split files name it (:func:`read_track_columns`). Elsewhere such a file
  is refused, naming ``--root COLLECTION``.

Every reader is loud: a one-line FormatError naming the file and the line (or record) for a
wrong column count, a token that is not a plain decimal number (``1_800``, ``nan``, ``inf``,
``true``), a non-integer frame or id, or an id twice in one frame. Nothing is guessed: cells
become metres only through the grid the caller names.
"""
from __future__ import annotations

import io
import json
import re
import warnings
from decimal import Decimal
from pathlib import Path

import numpy as np

from mvbench.errors import FormatError, UsageError
from mvbench.evaluation.files.decimals import comma_table
from mvbench.evaluation.files.frameset import distinct
from mvbench.fileio import atomic_open, read_text
from mvbench.grid import GroundGrid
from mvbench.tracking.tracks import TrackTable, exact_integers, track_table

FORMATS = ("auto", "csv", "json", "earlybird", "tracktacular")
#: Columns of the BEV MOT text after the optional sequence column: frame, id, x, y, score.
_MOT = {"frame": 0, "id": 1, "score": 6, "x": 7, "y": 8}
_MOT_UNUSED = (2, 3, 4, 5, 9)
_MOT_COLS = 10
_CSV_COLS = ("frame", "id", "x", "y", "score")
#: the text column of a collection's track file (CSV's first column, a JSON record's field)
SEQUENCE = "sequence"
_NUMBER = re.compile(rb"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
#: Bytes a numeric body may hold; anything else (letters but e/E, '_', '#') goes the slow way.
_ALLOWED = bytes(range(256)).translate(None, b"0123456789+-.eE, \t\r\n")


class _Lines:
    """Row index -> 1-based file line of the non-empty lines, computed only for an error."""

    def __init__(self, text: str, skip: int = 0):
        self.text, self.skip = text, skip

    def __getitem__(self, row: int) -> int:
        n = -1
        for i, line in enumerate(self.text.splitlines()):
            if i >= self.skip and line.strip():
                n += 1
                if n == row:
                    return i + 1
        return row + 1 + self.skip


def _scan(body: str, path, first_line: int, ncols: int) -> None:
    """Find the first bad line of a numeric body and raise naming it."""
    for i, line in enumerate(body.splitlines()):
        if not line.strip():
            continue
        toks = [t.strip() for t in line.split(",")]
        if len(toks) != ncols:
            raise FormatError(f"{len(toks)} comma-separated values, expected {ncols}", path, first_line + i)
        for t in toks:
            if not _NUMBER.fullmatch(t.encode()):
                raise FormatError(f"{t!r} is not a plain decimal number", path, first_line + i,
                                  hint="no NaN, inf, booleans or digit separators")
    raise FormatError("cannot parse the numbers", path, first_line)


def _numeric(body: str, path, first_line: int, ncols: int) -> np.ndarray:
    """The (rows, ncols) float array of a comma-separated numeric body; loud on any bad line."""
    if not body.strip():
        return np.zeros((0, ncols))
    raw = body.encode()
    if raw.translate(None, _ALLOWED) != raw:
        _scan(body, path, first_line, ncols)
    try:
        a = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, comments=None)
    except ValueError:
        _scan(body, path, first_line, ncols)
    if a.shape[1] != ncols:
        _scan(body, path, first_line, ncols)
    return a


def _plain_columns(body: str, ncols: int):
    """(frame and id as int64, the other columns as floats) of a comma-separated body whose rows
    all hold ``ncols`` plain numbers with integer frames and ids, each column parsed once (the
    float parse of 17-digit coordinates is most of the reading); None for anything else, which
    :func:`_numeric` and :func:`_integer_columns` then read, naming the line at fault."""
    raw = body.encode()                       # ASCII once checked: parsed as bytes (no 4-byte-wide copy)
    fast = comma_table(raw, ncols, 2)         # plain decimals straight from the bytes
    if fast is not None:
        return fast
    if not raw or raw.isspace() or raw.translate(None, _ALLOWED) != raw:
        return None
    try:
        with warnings.catch_warnings():       # numpy < 2 parses "1.5" or 2^64 through a float
            warnings.simplefilter("error", DeprecationWarning)
            ints = np.loadtxt(io.BytesIO(raw), delimiter=",", ndmin=2, comments=None, dtype=np.int64,
                              usecols=[0, 1])
        floats = np.loadtxt(io.BytesIO(raw), delimiter=",", ndmin=2, comments=None, usecols=list(range(2, ncols)))
    except (ValueError, OverflowError, DeprecationWarning):
        return None
    # every row has the last column (the float parse needs it) and no more (the commas count)
    if ints.shape[0] != floats.shape[0] or raw.count(b",") != floats.shape[0] * (ncols - 1):
        return None
    return ints, floats


def _integer_columns(body: str, a: np.ndarray, cols: dict, path, lines) -> dict:
    """{name: int64 column} of the frame / id columns ``cols`` (name -> column index) of the
    numeric body ``a`` was parsed from, read exactly: through numpy's integer parser when every
    token is a plain integer, else token by token (``1800.000000``, ``1e3``, ``1.5e-400``, values
    from 2^53 on, which the float parse rounds)."""
    if a.shape[0] == 0:
        return {name: np.zeros(0, np.int64) for name in cols}
    try:
        with warnings.catch_warnings():       # numpy < 2 parses "1.5" or 2^64 through a float
            warnings.simplefilter("error", DeprecationWarning)
            ints = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, comments=None, dtype=np.int64,
                              usecols=list(cols.values()))
        return {name: ints[:, j] for j, name in enumerate(cols)}
    except (ValueError, OverflowError, DeprecationWarning):
        pass
    rows = [ln for ln in body.split("\n") if ln.strip()]
    if len(rows) != a.shape[0]:
        raise FormatError("cannot tell the rows apart to read the integers exactly", path,
                          hint="one row per line, separated by newlines")
    toks = [r.split(",") for r in rows]
    return {name: exact_integers([t[k] for t in toks], name, path, lines) for name, k in cols.items()}


def _first_line(text: str) -> tuple[int, str, int]:
    """(0-based line number, stripped text, offset after it) of the first non-empty line; the
    rest of the file is not split (a large file is read once)."""
    start, n = 0, 0
    while start < len(text):
        end = text.find("\n", start)
        end = len(text) if end < 0 else end
        if text[start:end].strip():
            return n, text[start:end].strip(), min(end + 1, len(text))
        start, n = end + 1, n + 1
    return n, "", len(text)


def is_tracktacular(path, format) -> bool:
    """True when ``format`` names TrackTacular's multi-sequence layout, or is 'auto' and the file is one."""
    f = (format or "auto").lower()
    return f == "tracktacular" or (f == "auto" and sniff(path, read_text(path, "track file")) == "tracktacular")


def sniff(path, text: str) -> str:
    """'json', 'csv', 'earlybird' or 'tracktacular' from the file's first non-empty line."""
    first = _first_line(text)[1]
    if first.startswith("{") or str(path).lower().endswith(".json"):
        return "json"
    if first.lower().startswith(("frame", SEQUENCE)):
        return "csv"
    n = len(first.split(","))
    if n == _MOT_COLS:
        return "earlybird"
    if n == _MOT_COLS + 1:
        return "tracktacular"
    raise FormatError(f"cannot tell the track format: first line has {n} comma-separated values", path,
                      hint="name it with --format csv|json|earlybird|tracktacular")


def _read_csv(path, text: str, keep_order: bool):
    seq, table, lines = _csv_columns(path, text)
    if seq is not None:
        raise _has_sequences(path)
    return track_table(table, path, lines, keep_order)


def _has_sequences(path) -> UsageError:
    return UsageError("the track file has a 'sequence' column: it is scored against a collection", path,
                      hint="pass --root COLLECTION (a folder with train_datapath.csv / test_datapath.csv)")


def _csv_columns(path, text: str):
    """(sequence column or None, {column: values}, row -> line) of a track CSV: header
    ``[sequence,]frame,id,x,y[,score]``; a sequence is the text before a row's first comma."""
    hl, header, body_start = _first_line(text)
    if not header:
        raise FormatError("empty CSV: expected a header line 'frame,id,x,y[,score]'", path)
    cols = [c.strip().lower() for c in header.split(",")]
    seq_col = cols[0] == SEQUENCE
    cols = cols[1:] if seq_col else cols
    if cols[:4] != ["frame", "id", "x", "y"] or cols[4:] not in ([], ["score"]):
        raise FormatError(f"CSV header {header!r}", path, hl + 1,
                          hint="the header must be [sequence,]frame,id,x,y[,score] (metres)")
    body = text[body_start:]
    seqs = None
    if seq_col:
        seqs, body = _sequence_field(body, path, hl + 2)
    lines = _Lines(text, hl + 1)
    plain = _plain_columns(body, len(cols))
    if plain is not None:
        return seqs, {"frame": plain[0][:, 0], "id": plain[0][:, 1],
                      **{c: plain[1][:, k] for k, c in enumerate(cols[2:])}}, lines
    a = _numeric(body, path, hl + 2, len(cols))
    table = {c: a[:, k] for k, c in enumerate(cols)}
    table.update(_integer_columns(body, a, {"frame": 0, "id": 1}, path, lines))
    return seqs, table, lines


def _sequence_field(body: str, path, first_line: int) -> tuple[np.ndarray, str]:
    """(each non-empty row's sequence, the body without it): blank lines are kept so that the
    numeric body's line numbers stay the file's."""
    seqs, rest = [], []
    for i, line in enumerate(body.split("\n")):
        if not line.strip():
            rest.append("")
            continue
        name, sep, tail = line.partition(",")
        if not sep or not name.strip() or not tail.strip():
            raise FormatError("expected sequence,frame,id,x,y[,score]" if name.strip() else "column sequence: missing",
                              path, first_line + i, hint="each row names its sequence as the split files do, "
                              "e.g. DATASETS/scene5/config1/seq1")
        seqs.append(name.strip())
        rest.append(tail)
    return np.asarray(seqs, dtype=object), "\n".join(rest)


def read_track_columns(path, format: str = "auto"):
    """(sequence column or None, {column: values}, row -> line or record) of a CSV or JSON track
    file as written (frames and ids exact), before the per-table checks of ``track_table`` (a
    collection's file holds one table per sequence, each checked on its own)."""
    fmt = _format_name(format)
    text = read_text(path, "track file")
    fmt = sniff(path, text) if fmt == "auto" else fmt
    if fmt == "csv":
        return _csv_columns(path, text)
    if fmt == "json":
        return _json_columns(path, text)
    return None, None, None


def _json_number(v, path, where: str):
    if isinstance(v, bool) or not isinstance(v, (int, float, Decimal)):
        raise FormatError(f"{v!r} is not a number", path, where)
    return v


def _json_float(token: str):
    """A JSON number with a fraction or exponent: a float, or, from 2^53 on (where a float no
    longer holds every integer), the exact Decimal, so that a frame or id is read exactly."""
    f = float(token)
    return f if abs(f) < 2 ** 53 else Decimal(token)


def _read_json(path, text: str, keep_order: bool):
    seq, table, names = _json_columns(path, text)
    if seq is not None:
        raise _has_sequences(path)
    return track_table(table, path, names, keep_order)


def _json_columns(path, text: str):
    """(sequence column or None, {column: values}, record names) of an mvbench tracks JSON."""
    def bad_constant(c):
        raise FormatError(f"{c} is not a finite number", path)
    try:
        doc = json.loads(text, parse_constant=bad_constant, parse_float=_json_float)
    except json.JSONDecodeError as e:
        raise FormatError(f"invalid JSON: {e.msg}", path, e.lineno) from None
    except (ValueError, RecursionError) as e:       # an integer of over 4 300 digits; deep nesting
        raise FormatError(f"invalid JSON: {str(e).splitlines()[0][:80]}", path) from None
    if not isinstance(doc, dict) or doc.get("mvbench_tracks") != 1 or not isinstance(doc.get("tracks"), list):
        raise FormatError("not an mvbench tracks JSON", path,
                          hint='expected {"mvbench_tracks": 1, "tracks": [{"frame", "id", "x", "y"[, "score"]}]}')
    recs = doc["tracks"]
    first = recs[0] if recs and isinstance(recs[0], dict) else {}
    keys = ("frame", "id", "x", "y", "score") if "score" in first else ("frame", "id", "x", "y")
    with_seq = SEQUENCE in first
    cols = {k: [] for k in keys}
    seqs = []
    for i, r in enumerate(recs):
        if not isinstance(r, dict) or set(r) != set(keys) | ({SEQUENCE} if with_seq else set()):
            raise FormatError(f"record needs exactly the fields {', '.join(((SEQUENCE,) if with_seq else ()) + keys)}",
                              path, f"tracks[{i}]")
        if with_seq:
            if not isinstance(r[SEQUENCE], str) or not r[SEQUENCE].strip():
                raise FormatError(f"{r[SEQUENCE]!r} is not a sequence path", path, f"tracks[{i}].sequence")
            seqs.append(r[SEQUENCE].strip())
        for k in keys:
            cols[k].append(_json_number(r[k], path, f"tracks[{i}].{k}"))
    names = [f"tracks[{i}]" for i in range(len(recs))]
    table = {k: exact_integers(v, k, path, [f"{n}.{k}" for n in names]) if k in ("frame", "id")
             else _json_floats(v, path, k) for k, v in cols.items()}
    return (np.asarray(seqs, dtype=object) if with_seq else None), table, names


def _json_floats(values: list, path, key: str) -> np.ndarray:
    try:
        return np.asarray([float(v) for v in values], dtype=np.float64)
    except OverflowError:
        i = next(i for i, v in enumerate(values) if abs(v) > 1e308)
        raise FormatError("number too large for a float", path, f"tracks[{i}].{key}") from None


def _read_mot(path, text: str, grid: GroundGrid | None, seq_col: bool, sequence, keep_order: bool):
    if grid is None:
        raise UsageError("BEV MOT text is in grid cells: name the dataset (--dataset/--root)", path)
    off = 1 if seq_col else 0
    a = _numeric(text, path, 1, _MOT_COLS + off)
    lines = _Lines(text)
    ints = _integer_columns(text, a, {"frame": off, "id": 1 + off}, path, lines)
    rows = np.arange(a.shape[0])
    if seq_col and a.shape[0]:
        seqs = distinct(a[:, 0])
        if sequence is None and seqs.size > 1:
            raise FormatError(f"{seqs.size} sequences ({', '.join(f'{s:g}' for s in seqs[:5])}); pick one",
                              path, hint="pass sequence=<number> (--sequence)")
        pick = seqs[0] if sequence is None else float(sequence)
        rows = np.flatnonzero(a[:, 0] == pick)
        if rows.size == 0:
            raise FormatError(f"no rows of sequence {sequence}", path)
        a = a[rows]
    bad = np.flatnonzero((a[:, [c + off for c in _MOT_UNUSED]] != -1).any(1))
    if bad.size:
        raise FormatError("columns 3-6 and 10 must be -1 (a BEV track has no image box)", path,
                          lines[int(rows[bad[0]])], hint="is this an image-plane MOT file?")
    xy = grid.cell_to_xy(a[:, [_MOT["x"] + off, _MOT["y"] + off]])
    cols = {"frame": ints["frame"][rows], "id": ints["id"][rows], "x": xy[:, 0], "y": xy[:, 1],
            "score": a[:, 6 + off]}
    return track_table(cols, path, RowSubset(lines, rows), keep_order=keep_order)


def read_sequences(path, grid: GroundGrid | None, keep_order: bool = True) -> dict:
    """Every sequence of a TrackTacular file: {sequence number: TrackTable} (file order)."""
    text = read_text(path, "track file")
    a = _numeric(text, path, 1, _MOT_COLS + 1)
    seqs = distinct(a[:, 0]) if a.shape[0] else np.zeros(0)
    out = {}
    for s in seqs.tolist():
        out[int(s) if float(s).is_integer() else s] = _read_mot(path, text, grid, True, s, keep_order)
    return out or {0: track_table({"frame": np.zeros(0, np.int64), "id": np.zeros(0, np.int64),
                                   "x": np.zeros(0), "y": np.zeros(0), "score": np.zeros(0)}, keep_order=keep_order)}


class RowSubset:
    """Row of a selection (``rows``) -> the file line (or record) ``lines`` gives its row."""

    def __init__(self, lines: _Lines, rows: np.ndarray):
        self.lines, self.rows = lines, rows

    def __getitem__(self, i: int) -> int:
        return self.lines[int(self.rows[i])]


def _format_name(format) -> str:
    fmt = (format or "auto").lower()
    if fmt not in FORMATS:
        raise UsageError(f"unknown track format {format!r}", hint="use " + "|".join(FORMATS))
    return fmt


def track_format(path, format: str = "auto") -> str:
    """The format :func:`read_tracks` reads ``path`` as: ``format``, or the one ``auto`` finds."""
    fmt = _format_name(format)
    return sniff(path, read_text(path, "track file")) if fmt == "auto" else fmt


def read_tracks(path, format: str = "auto", grid: GroundGrid | None = None, sequence=None,
                keep_order: bool = False):
    """Read a track file into a validated track DataFrame in metres (see the module docstring).

    ``grid`` converts the BEV MOT text's cells to metres; ``sequence`` picks one sequence of a
    TrackTacular file; ``keep_order`` keeps the file's row order within each frame.
    """
    return read_track_table(path, format, grid, sequence, keep_order).dataframe()


def read_track_table(path, format: str = "auto", grid: GroundGrid | None = None, sequence=None,
                     keep_order: bool = False) -> TrackTable:
    """:func:`read_tracks` as the :class:`~mvbench.tracking.tracks.TrackTable` scoring takes (no pandas)."""
    fmt = _format_name(format)
    text = read_text(path, "track file")
    if fmt == "auto":
        fmt = sniff(path, text)
    if fmt == "csv":
        return _read_csv(path, text, keep_order)
    if fmt == "json":
        return _read_json(path, text, keep_order)
    return _read_mot(path, text, grid, fmt == "tracktacular", sequence, keep_order)


def _fmt(v) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def tracks_text(df, format: str = "csv", grid: GroundGrid | None = None, sequence: int = 0) -> str:
    """The text of a track file (``csv``, ``json``, ``earlybird`` or ``tracktacular``)."""
    t = track_table(df)
    has_score = "score" in t.columns
    fmt = format.lower()
    if fmt == "csv":
        cols = ["frame", "id", "x", "y"] + (["score"] if has_score else [])
        rows = zip(*[t[c].tolist() for c in cols])
        return ",".join(cols) + "\n" + "".join(",".join(_fmt(v) for v in r) + "\n" for r in rows)
    if fmt == "json":
        keys = ["frame", "id", "x", "y"] + (["score"] if has_score else [])
        recs = [dict(zip(keys, r)) for r in zip(*[t[c].tolist() for c in keys])]
        return json.dumps({"mvbench_tracks": 1, "tracks": recs}) + "\n"
    if fmt in ("earlybird", "tracktacular"):
        if grid is None:
            raise UsageError("the BEV MOT text is in grid cells: name the dataset (--dataset/--root)")
        c = grid.xy_to_cell(np.column_stack([t["x"], t["y"]]), rounding=False)
        score = t["score"] if has_score else np.ones(len(t))
        lead = f"{float(sequence):f}," if fmt == "tracktacular" else ""
        return "".join(f"{lead}{f}.000000,{i}.000000,-1.000000,-1.000000,-1.000000,-1.000000,{s:f},{x:f},{y:f},-1.000000\n"
                       for f, i, s, x, y in zip(t["frame"].tolist(), t["id"].tolist(), score.tolist(),
                                                c[:, 0].tolist(), c[:, 1].tolist()))
    raise UsageError(f"cannot write track format {format!r}", hint="use csv, json, earlybird or tracktacular")


def write_tracks(df, path, format: str = "csv", grid: GroundGrid | None = None, force: bool = False,
                 sequence: int = 0) -> Path:
    """Write a track table atomically (never over an existing file without ``force``)."""
    text = tracks_text(df, format, grid, sequence)
    with atomic_open(path, "w", force) as f:
        f.write(text)
    return Path(path)
