"""The fast path of annotations_positions/<frame>.json: a typed decode (msgspec) straight to the
arrays :func:`mvbench.datasets.annotations.parse_frame` builds, for files in the usual form.

It gives exactly the arrays the general parse gives, or None, and then the general parse runs
(with its errors, naming the record). It takes only files that every rule of the general parse
accepts without a choice to make:

- ASCII text that msgspec decodes as a list of objects with exactly the keys ``personID``,
  ``positionID`` (integers, not booleans), ``views`` (a list of objects with exactly
  ``xmin, ymin, xmax, ymax``, JSON numbers, and optionally ``viewNum``, an integer);
- every record with ``n_views`` views, view ``j`` numbered ``j`` (or not numbered);
- ids and positionIDs within int64, positionIDs within the grid; every coordinate finite and
  not a negative zero (``-0`` is 0.0 to the general parse, -0.0 to msgspec).

Anything else (another key, a string coordinate, NaN, a view out of order, non-ASCII text, ...)
goes to the general parse. A missing msgspec (it is a dependency; a broken install) only
makes loading slower.
"""
from itertools import chain
from operator import attrgetter

import numpy as np

try:                     # no ``from __future__ import annotations`` here: msgspec reads these types
    import msgspec
except ImportError:      # pragma: no cover - msgspec is a dependency
    msgspec = None
else:
    def _types(number):
        """(record, view) Struct types whose box coordinates are ``number``s."""
        class View(msgspec.Struct, forbid_unknown_fields=True, gc=False):
            xmin: number
            ymin: number
            xmax: number
            ymax: number
            viewNum: int | msgspec.UnsetType = msgspec.UNSET

        class Record(msgspec.Struct, forbid_unknown_fields=True, gc=False):
            personID: int
            positionID: int
            views: list[View]
        return Record

    #: integer coordinates first (the usual files': a quarter faster, no float objects made),
    #: then any JSON number
    _DECODERS = tuple(msgspec.json.Decoder(list[_types(t)]) for t in (int, float))
    _UNSET = msgspec.UNSET
    _REFUSED = (msgspec.ValidationError, msgspec.DecodeError)

_VIEWS, _NUMBER, _BOX = attrgetter("views"), attrgetter("viewNum"), attrgetter("xmin", "ymin", "xmax", "ymax")


def decode_frame(text: bytes, n_views: int, n_positions: int | None):
    """(ids int64 (n,), pids int64 (n,), boxes float64 (n, n_views, 4), NaN = no box) of an
    annotation file's bytes, or None where the general parse must decide."""
    got = decode_frames([text], n_views, n_positions)
    return None if got is None else got[1:]


def decode_frames(texts: list[bytes], n_views: int, n_positions: int | None, narrow: bool = False):
    """:func:`decode_frame` of many files at once: (counts (files,), ids, pids, boxes), the
    files' records one after the other, or None where any file must go to the general parse
    (then each file is decoded on its own). ``narrow``: boxes of whole pixels within
    :data:`HALF_EXACT` come as float16 (the same values, bit for bit, once widened), else float64."""
    if msgspec is None:
        return None
    records, counts, whole = [], [], True
    for text in texts:
        if not isinstance(text, bytes) or not text.isascii():
            return None
        for k, decoder in enumerate(_DECODERS):
            try:
                got = decoder.decode(text)
                break
            except _REFUSED:
                continue
        else:
            return None
        whole = whole and k == 0                            # integer coordinates only, so far
        records += got
        counts.append(len(got))
    n = len(records)
    try:
        ids = np.array([r.personID for r in records], dtype=np.int64)
        pids = np.array([r.positionID for r in records], dtype=np.int64)
    except OverflowError:
        return None
    if n and (pids.min() < 0 or (n_positions is not None and pids.max() >= n_positions)):
        return None
    per_record = list(map(_VIEWS, records))
    if any(len(v) != n_views for v in per_record):
        return None
    views = list(chain.from_iterable(per_record))
    numbers = list(map(_NUMBER, views))
    order = list(range(n_views)) * n
    if numbers != order and [k if m is _UNSET else m for m, k in zip(numbers, order)] != order:
        return None
    boxes = _whole_boxes(views, n, n_views, narrow) if whole else None
    if boxes is None:     # an integer coordinate is rounded to a double as the general parse rounds it
        boxes = _gathered(views, n, n_views, np.float64)    # None: an integer beyond any double
        if boxes is None or not np.isfinite(boxes).all() or (np.signbit(boxes) & (boxes == 0)).any():
            return None
        boxes[(boxes == -1.0).all(axis=2)] = np.nan         # (-1, -1, -1, -1): the camera has no box
    return np.array(counts, dtype=np.int64), ids, pids, boxes


#: whole pixels up to this size are exact in float16 (11 significant bits)
HALF_EXACT = 2048


def _gathered(views: list, n: int, n_views: int, dtype):
    """The views' box coordinates as an (n, n_views, 4) array of ``dtype``, or None where one
    does not fit it."""
    try:
        return np.fromiter(chain.from_iterable(map(_BOX, views)), dtype, 4 * len(views)).reshape(n, n_views, 4)
    except OverflowError:
        return None


def _whole_boxes(views: list, n: int, n_views: int, narrow: bool):
    """The boxes of integer coordinates, or None where the float path must decide (an integer
    beyond 2**53, where the general parse's rounding to a double is the rule): int64 first, so
    there is no NaN, infinity or -0.0 to look for (an integer -0 is 0)."""
    raw = _gathered(views, n, n_views, np.int64)
    top = 0 if raw is None or not raw.size else max(int(raw.max()), -int(raw.min()))
    if raw is None or top > 2 ** 53:
        return None
    none = (raw == -1).all(axis=2)                           # (-1, -1, -1, -1): the camera has no box
    boxes = raw.astype(np.float16 if narrow and top <= HALF_EXACT else np.float64)
    boxes[none] = np.nan
    return boxes
