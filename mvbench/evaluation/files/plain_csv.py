"""The fast path of a CSV detection file: a file in the plain form read without pandas (whose
import alone is half a second), giving exactly the columns the pandas reader
(:func:`mvbench.evaluation.files.readers._read_csv`) gives, or None, and then that reader runs.

The plain form: ASCII; no quote, comment, space, tab or carriage return; a header of distinct
known lower-case names with ``frame``, ``x`` and ``y``; at least one row, every row with one
field per name and no blank line; numbers that :func:`mvbench.evaluation.files.decimals.comma_table`
reads (correctly rounded, as pandas) to finite values other than -0 (pandas reads an integer
``-0`` as 0.0); a ``sequence`` column first, its fields paths (with a ``/``) that pandas reads as
text (not one of its missing-value words). Anything else goes to the pandas reader, which
decides and gives its usual errors.
"""
from __future__ import annotations

import numpy as np

from mvbench.evaluation.files.decimals import comma_table

#: pandas' default missing-value words with a "/" (the others have none, so no path is one)
_NA_WITH_SLASH = {"#N/A", "#N/A N/A", "N/A", "n/a"}
_REFUSED_BYTES = b'"# \t\r'


def plain_csv_columns(data: bytes, known: tuple[str, ...], sequence: str):
    """({column: values} (numbers float64, ``sequence`` an object array of str), rows) of a plain
    CSV file's bytes with column names from ``known`` (``sequence``, if there, first), or None
    where pandas must read it."""
    if not data.isascii() or any(c in data for c in _REFUSED_BYTES):
        return None
    head, _, body = data.partition(b"\n")
    names = head.decode().split(",")
    if len(set(names)) != len(names) or not set(names) <= set(known) or not {"frame", "x", "y"} <= set(names) \
            or any(n != n.lower() for n in names) or not body.strip(b"\n"):
        return None
    out = {}
    if sequence in names:
        if names[0] != sequence:
            return None
        split = _first_fields(body)
        if split is None:
            return None
        out[sequence], body = split
        names = names[1:]
    table = comma_table(body, len(names), 0)      # a blank line, a space, a token that is no number: None
    if table is None:
        return None
    values = table[1]
    if not np.isfinite(values).all() or (np.signbit(values) & (values == 0)).any():
        return None
    out.update({name: np.ascontiguousarray(values[:, k]) for k, name in enumerate(names)})
    return out, values.shape[0]


def _first_fields(body: bytes):
    """(each row's first field as str, an object array; the rows without it) of a body whose
    rows all hold a comma, or None. The fields are compared as bytes windows, row against row,
    so only where the field changes (a sequence's rows mostly follow each other) is one sliced."""
    buf = np.frombuffer(body, np.uint8)
    newlines = np.flatnonzero(buf == 10)
    starts = np.r_[0, newlines + 1][:len(newlines) + (not body.endswith(b"\n"))]
    ends = np.r_[newlines, len(buf)][:len(starts)]
    commas = np.flatnonzero(buf == 44)
    if not len(commas):
        return None
    first = commas[np.minimum(np.searchsorted(commas, starts), len(commas) - 1)]
    if (first >= ends).any() or (first == starts).any():
        return None                                # a row without a comma, or an empty field
    width = first - starts
    top = int(width.max())
    if top * len(starts) > 1 << 26:                # very long fields: each row's sliced
        change = np.ones(len(starts), bool)
    else:
        rows = np.lib.stride_tricks.sliding_window_view(np.r_[buf, np.zeros(top, np.uint8)], top)[starts]
        rows[np.arange(top) >= width[:, None]] = 0                 # the bytes after each field
        change = np.r_[True, (rows[1:] != rows[:-1]).any(axis=1)]
    runs = np.flatnonzero(change)
    spelled = [body[a:b].decode() for a, b in zip(starts[runs].tolist(), first[runs].tolist())]
    if any("/" not in v or v in _NA_WITH_SLASH for v in set(spelled)):
        return None
    cut = np.zeros(len(buf) + 1, np.int8)          # drop each row's bytes from its start to its first comma
    cut[starts] += 1
    cut[first + 1] -= 1
    keep = np.cumsum(cut[:-1], dtype=np.int8) == 0               # 1 inside a first field, else 0
    return np.asarray(spelled, dtype=object)[np.cumsum(change) - 1], buf[keep].tobytes()
