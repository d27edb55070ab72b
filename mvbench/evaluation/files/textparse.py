"""Whitespace text tables (the field's ``frame gx gy`` files): fast vectorised parsers and the
line-by-line parser that names the bad line.
"""
from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from mvbench.errors import FormatError
from mvbench.evaluation.files.decimals import floats, padded, parts, points


def line_of_row(path: Path, row: int, skip_header: bool = False) -> int:
    """1-based file line of data row ``row`` (blank and '#' lines are not rows)."""
    n = -2 if skip_header else -1
    lineno = 1
    with open(path, "rb") as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith(b"#"):
                continue
            n += 1
            if n == row:
                return lineno
    return lineno


def first_content_line(path: Path) -> int:
    with open(path, "rb") as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if s and not s.startswith(b"#"):
                return lineno
    return 1


#: the bytes a table read by the decimal reader may hold: whitespace and numbers
_DECIMAL_BYTES = b"0123456789-.eE+ \t\n\r\x0b\x0c"


def _parse_fast(data: bytes) -> np.ndarray | None:
    """(rows, cols) floats of a clean whitespace table, or None to let the slow path explain.

    Counts the tokens of every line (vectorised over the bytes) so that ragged lines are never
    silently re-aligned, then reads all numbers at once: plain decimals straight from the bytes
    (:mod:`~mvbench.evaluation.files.decimals`), anything else in one numpy call.
    """
    if not data.strip():
        return np.zeros((0, 0))
    if b"#" in data:
        return None
    buf = padded(data)
    delim = (buf == 32) | ((buf - np.uint8(9)) <= 4)          # space, \t \n \v \f \r
    starts = np.flatnonzero(delim[:-1] & ~delim[1:]) + 1
    ends = np.flatnonzero(~delim[:-1] & delim[1:]) + 1
    nc = _columns(buf, starts, ends)
    if nc is None:
        return None
    vals = None
    if not data.translate(None, _DECIMAL_BYTES):
        found = points(buf, starts, ends)
        if found is not None:
            vals = floats(parts(buf, starts, ends, *found), buf, starts, ends)
    if vals is None:
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("error")          # a token numpy cannot read raises, not truncates
            try:
                vals = np.fromstring(data.decode("ascii"), dtype=np.float64, sep=" ")
            except (ValueError, DeprecationWarning, UnicodeDecodeError):
                return None
    if vals.size != starts.size or not np.isfinite(vals).all():
        return None
    return vals.reshape(-1, nc)


def _columns(buf: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> int | None:
    """The tokens per line when every line that has any has as many, else None. A line ends
    after token i where a newline lies between it and the next: the byte after it where that
    gap is one byte (the usual single separator), a search of the newlines elsewhere."""
    broken = buf[ends] == 10
    gap = starts[1:] - ends[:-1]
    long = np.flatnonzero(gap > 1)
    if long.size:
        nl = np.flatnonzero(buf == 10)
        broken[long] = np.searchsorted(nl, starts[long + 1]) > np.searchsorted(nl, ends[long])
    last = np.flatnonzero(broken[:-1])                  # the last token of each line but the last
    nc = int(last[0]) + 1 if last.size else starts.size
    if starts.size % nc or last.size != starts.size // nc - 1 or (last.size and (last[-1] + 1 != starts.size - nc
                                                                                 or (np.diff(last) != nc).any())):
        return None
    return nc


def pandas_float_options() -> dict:
    """``read_csv`` options that make pandas parse floats correctly rounded (as Python and numpy
    do): pandas < 2's default C converter is off by one unit in the last place on about one token
    in ten (long decimals, integers from 2^53 on; ``python tools/studies/pandas_floats.py``); its
    round-trip converter is exact. pandas >= 2
    is exact by default (and pandas 3 deprecates the option)."""
    import pandas as pd

    return {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 2 else {}


def _parse_pandas(data) -> np.ndarray | None:
    """pandas' C parser (faster than :func:`_parse_fast`, used only when pandas is loaded).

    Tries single spaces first (the field's files; ~2x faster), then any whitespace.
    """
    import pandas as pd

    for sep in (" ", r"\s+"):
        try:
            df = pd.read_csv(io.BytesIO(data) if isinstance(data, bytes) else data, sep=sep, header=None,
                             dtype=np.float64, engine="c", **pandas_float_options())
        except pd.errors.EmptyDataError:
            return np.zeros((0, 0))
        except (ValueError, pd.errors.ParserError, UnicodeDecodeError):
            continue
        arr = df.to_numpy(dtype=np.float64)
        if np.isfinite(arr).all():
            return arr
    return None


#: Files larger than this are parsed by pandas' C reader even when pandas is not loaded yet (its
#: import costs less than the numpy parser's extra time and memory on them).
PANDAS_BYTES = 16 << 20


def read_text_table(p: Path, layout) -> np.ndarray:
    """(rows, cols) floats of a whitespace text file; FormatError naming the line otherwise.

    Both fast paths accept only clean rectangular numeric tables and give the same numbers;
    anything else goes to the line-by-line parser, which names the bad line.
    """
    import sys

    from mvbench.fileio import check_line_lengths, read_bytes

    data = read_bytes(p, "detection file")
    check_line_lengths(data, p, "a detection line")
    if "pandas" in sys.modules or len(data) > PANDAS_BYTES:
        arr = None if b"#" in data or b"_" in data else _parse_pandas(data)
    else:
        arr = _parse_fast(data)
    if arr is None:
        arr = _read_text_slow(p, layout)   # raises with the line number
    return arr


def column_hint(nc: int) -> str:
    if nc == 4:
        return ("for 'frame gx gy score' pass --score-column 4; for mvRPN's 'idx pid gx gy' use "
                "--format mvrpn-gt; for ids write a CSV with header frame,x,y,score,id")
    return "the field format is 'frame x y' with whitespace between, one detection per line"


def _read_text_slow(p: Path, layout) -> np.ndarray:
    """Line-by-line parse of a whitespace file; raises FormatError at the first bad line."""
    rows: list[list[float]] = []
    ncols = None
    with open(p, "rb") as f:
        for lineno, line in enumerate(f, 1):
            s = line.strip()
            if not s or s.startswith(b"#"):
                continue
            toks = s.split()
            try:
                vals = [_to_float(t) for t in toks]
            except ValueError:
                bad = next(t for t in toks if not _is_float(t))
                raise FormatError(f"not a number: {bad.decode(errors='replace')!r}", p, lineno,
                                  hint="expected whitespace-separated numbers 'frame x y'") from None
            if not all(math.isfinite(v) for v in vals):
                raise FormatError("NaN or infinite value", p, lineno,
                                  hint="every frame and coordinate must be a finite number")
            if ncols is None:
                ncols = len(vals)
                if layout.ncols is not None and ncols != layout.ncols:
                    raise FormatError(f"{ncols} columns, format {layout.name!r} expects {layout.ncols}",
                                      p, lineno, hint=column_hint(ncols))
            elif len(vals) != ncols:
                raise FormatError(f"{len(vals)} columns where earlier lines have {ncols}", p, lineno)
            rows.append(vals)
    if not rows:
        return np.zeros((0, layout.ncols or 3))
    return np.asarray(rows, dtype=np.float64)


def _to_float(t: bytes) -> float:
    """float() without Python's extras: '1_800' (digit grouping) is not a number in a data file."""
    if b"_" in t:
        raise ValueError(t)
    return float(t)


def _is_float(t: bytes) -> bool:
    try:
        _to_float(t)
        return True
    except ValueError:
        return False
