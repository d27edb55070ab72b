"""Readers for annotations_positions/*.json and annotations_positions_outside/*.json."""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mvbench.errors import DataError, UsageError
from mvbench.fileio import read_bytes


@dataclass
class FrameAnnotations:
    """One frame's people as arrays: ids (n,), pids (n,), boxes (n, V, 4) pixels, NaN = no box."""

    ids: np.ndarray
    pids: np.ndarray
    boxes: np.ndarray
    sha256: str = ""            # of the file's bytes (read_frame), for the dataset's one annotations hash
    #: who the whole rig sees, when known beforehand (read from the cache: computed for every frame at
    #: once; a camera subset's frame, Dataset.with_cameras: the rig's, as the GT stays the rig's)
    seen: np.ndarray | None = None

    @property
    def visible(self) -> np.ndarray:
        """(n,) True where at least one view has a box (the field's gt.txt rule); on a camera
        subset, a view of the whole rig (the ground truth does not shrink with the cameras)."""
        if self.seen is not None:
            return self.seen
        return ~np.all(np.isnan(self.boxes[:, :, 0]), axis=1)

    def with_views(self, views) -> "FrameAnnotations":
        """The same people with the boxes of ``views`` (0-based) only; ``visible`` unchanged."""
        return FrameAnnotations(self.ids, self.pids, self.boxes[:, list(views)], self.sha256, self.visible)


def load_json(path: Path):
    """A dataset JSON file (regular files only, through fileio); every failure is a DataError."""
    from mvbench.fileio import parse_json

    try:
        data = read_bytes(path, "dataset file")
    except UsageError as e:
        raise DataError(e.detail, path) from None
    return parse_json(data, path, DataError)


def _integer(value, what: str, path: Path, where: str) -> int:
    """A JSON integer (not a boolean, not fractional, not a string)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise DataError(f"{what} must be an integer, got {value!r}", path, where)
    return value


def read_frame(path: Path, n_views: int, n_positions: int | None = None) -> FrameAnnotations:
    """Parse one annotations_positions/<frame>.json; validates every record against ``n_views``
    and, when given, the grid's ``n_positions`` (positionID in 0..n_positions-1)."""
    return parse_frame(_bytes(path), path, n_views, n_positions)


#: the cache's kind of parsed annotation files (its number changes with what they parse to)
CACHE_KIND = "annotations-1"


def read_frames(paths: list[Path], n_views: int, n_positions: int | None = None) -> list[FrameAnnotations]:
    """:func:`read_frame` of each of ``paths``, through mvbench's cache (:mod:`mvbench.datasets.cache`):
    each file is read once and its bytes hashed, and the arrays parsed from the same bytes
    before are read back instead of parsing the JSON again. The result is the parse's, and so
    are the errors: an entry is used only when it checks out, and what is parsed and stored
    is always the bytes the key hashes."""
    from mvbench.datasets import cache
    from mvbench.datasets.annotation_decoder import decode_frames

    texts = _all_bytes(paths)                 # read once: what is hashed is what is parsed
    digests = [hashlib.sha256(t).hexdigest() for t in texts]
    key = hashlib.sha256(f"{CACHE_KIND} {n_views}\n{''.join(digests)}".encode()).hexdigest()
    kept = cache.load(CACHE_KIND, key)
    if kept is not None:
        frames = _from_arrays(kept, digests, n_views, n_positions)
        if frames is not None:
            return frames
    decoded = decode_frames(texts, n_views, n_positions, narrow=True)   # the usual form, every file at once
    if decoded is None:
        frames = [parse_frame(t, p, n_views, n_positions) for t, p in zip(texts, paths)]
        decoded = (np.array([len(a.ids) for a in frames], dtype=np.int64),
                   np.concatenate([a.ids for a in frames]) if frames else np.zeros(0, np.int64),
                   np.concatenate([a.pids for a in frames]) if frames else np.zeros(0, np.int64),
                   np.concatenate([a.boxes for a in frames]) if frames else np.zeros((0, n_views, 4)))
    arrays = dict(zip(("counts", "ids", "pids", "boxes"), decoded))
    boxes = arrays["boxes"]                 # float16 from the fast path where that is exact, else float64
    cache.store(CACHE_KIND, key, {**arrays, "boxes": boxes if boxes.dtype == np.float16 else _narrowest(boxes)})
    return _from_arrays(arrays, digests, n_views, n_positions)


def _narrowest(boxes: np.ndarray) -> np.ndarray:
    """``boxes`` as the narrowest float type that gives them back bit for bit (pixel boxes up to
    2048 with NaN for no box: float16, a quarter of the cache entry)."""
    for dtype in (np.float16, np.float32):
        with np.errstate(over="ignore", invalid="ignore"):         # too large for it: not taken
            narrow = boxes.astype(dtype)
        if np.array_equal(narrow.astype(np.float64).view(np.uint64), boxes.view(np.uint64)):
            return narrow
    return boxes


def _from_arrays(kept: dict, digests: list[str], n_views: int, n_positions: int | None):
    """The frames of a cache entry, or None where it does not fit (then the files are parsed,
    which also raises their errors: a positionID beyond this grid, say)."""
    try:
        counts, ids, pids, boxes = kept["counts"], kept["ids"], kept["pids"], kept["boxes"]
        ok = (counts.shape == (len(digests),) and counts.dtype == np.int64 and (counts >= 0).all()
              and ids.dtype == pids.dtype == np.int64 and boxes.dtype in (np.float16, np.float32, np.float64)
              and ids.shape == pids.shape == (int(counts.sum()),) and boxes.shape == (len(ids), n_views, 4))
    except (KeyError, AttributeError):
        return None
    if not ok or (len(pids) and (pids.min() < 0 or (n_positions is not None and pids.max() >= n_positions))):
        return None
    boxes = boxes.astype(np.float64, copy=False)            # stored as narrow as they go (_narrowest)
    ends = np.cumsum(counts).tolist()
    seen = ~np.all(np.isnan(boxes[:, :, 0]), axis=1)           # ``visible`` of every frame at once
    return [FrameAnnotations(ids[a:b], pids[a:b], boxes[a:b], d, seen[a:b])
            for a, b, d in zip([0] + ends, ends, digests)]


def _bytes(path: Path) -> bytes:
    try:
        return read_bytes(path, "dataset file")
    except UsageError as e:
        raise DataError(e.detail, path) from None


def _all_bytes(paths: list[Path]) -> list[bytes]:
    """:func:`_bytes` of each of ``paths`` (one folder's files opened relative to it)."""
    from mvbench.fileio import read_many
    try:
        return read_many(paths, "dataset file")
    except UsageError as e:
        raise DataError(e.detail, e.path) from None


def parse_frame(text: bytes, path: Path, n_views: int, n_positions: int | None = None) -> FrameAnnotations:
    """:func:`read_frame` of a file's bytes ``text`` (``path`` names it in errors)."""
    from mvbench.datasets.annotation_decoder import decode_frame
    from mvbench.fileio import parse_json

    digest = hashlib.sha256(text).hexdigest()
    fast = decode_frame(text, n_views, n_positions)     # the usual form, decoded straight to arrays
    if fast is not None:
        return FrameAnnotations(*fast, digest)
    data = parse_json(text, path, DataError)
    if not isinstance(data, list):
        raise DataError("expected a JSON list of person records", path)
    ids, pids, boxes = _records(data, path, n_views, n_positions)
    return FrameAnnotations(ids, pids, boxes, digest)


def _records(data: list, path: Path, n_views: int, n_positions: int | None):
    """(ids, pids, boxes) of any list of records, record by record: the first irregular one
    is a DataError naming it."""
    n = len(data)
    ids, pids = [0] * n, [0] * n
    shown: dict[tuple[int, int], tuple] = {}          # (person, view) -> box; a view given twice: the last
    none = (-1.0, -1.0, -1.0, -1.0)
    for i, rec in enumerate(data):                     # one pass, the messages built only on an error
        if not isinstance(rec, dict):
            raise DataError("record is not an object", path, f"record {i}")
        try:
            pid, person, views = rec["positionID"], rec["personID"], rec["views"]
        except KeyError as e:
            raise DataError(f"record has no {e.args[0]!r} key", path, f"record {i}") from None
        if type(pid) is not int or type(person) is not int:       # JSON: int or bool
            _integer(pid, "positionID", path, f"record {i}")
            _integer(person, "personID", path, f"record {i}")
        if not -2 ** 63 <= person < 2 ** 63:
            raise DataError(f"personID {person} is out of range", path, f"record {i}")
        if pid < 0 or (n_positions is not None and pid >= n_positions):
            top = f"0..{n_positions - 1}" if n_positions is not None else "0 or more"
            raise DataError(f"positionID {pid} is outside the grid ({top})", path, f"record {i}")
        if pid >= 2 ** 63:
            raise DataError(f"positionID {pid} is out of range", path, f"record {i}")
        ids[i], pids[i] = person, pid
        if type(views) is not list or len(views) != n_views:
            got = len(views) if isinstance(views, list) else type(views).__name__
            raise DataError(f"has {got} views but the calibration has {n_views} cameras", path, f"record {i}")
        for j, v in enumerate(views):
            try:
                vn = v.get("viewNum", j)
                b = (float(v["xmin"]), float(v["ymin"]), float(v["xmax"]), float(v["ymax"]))
            except (KeyError, TypeError, ValueError, AttributeError, OverflowError):
                raise DataError(f"view {j} needs numeric xmin, ymin, xmax, ymax", path, f"record {i}") from None
            if type(vn) is not int:
                _integer(vn, "viewNum", path, f"record {i}")
            if not 0 <= vn < n_views:
                raise DataError(f"viewNum {vn} outside 0..{n_views - 1}", path, f"record {i}")
            if b != none:
                shown[(i, vn)] = b
    boxes = np.full((n, n_views, 4), np.nan)
    if shown:
        at = np.array(list(shown), dtype=np.int64)
        boxes[at[:, 0], at[:, 1]] = np.array(list(shown.values()), dtype=np.float64)
    return np.array(ids, dtype=np.int64), np.array(pids, dtype=np.int64), boxes


def read_outside(path: Path, n_views: int, unit: float, merge_radius: float = 0.05) -> list[dict]:
    """Parse one *_outside.json / *_all.json file into people (world metres).

    The files hold per-camera lists whose ``outside_id`` is local to the camera; observations
    of the same person in several cameras share the same world point, so observations whose
    points lie within ``merge_radius`` metres are merged into one person. Accepts both key
    spellings: "2d"/"standing_point_2d" and "3d"/"standing_point_world". ``unit`` = metres per
    file unit of the world points (Wildtrack+ cm: 0.01). As MvCHM's Wildtrack loader, an outsider
    whose four box values are all -1 is skipped, and ``outside_id`` may be absent (its index in
    the camera's list then).
    """
    data = load_json(path)
    if not isinstance(data, list):
        raise DataError("expected a JSON list of {cam_id, outsiders} entries", path)
    people: list[dict] = []
    for i, entry in enumerate(data):
        where = f"entry {i}"
        try:
            cam = _integer(entry["cam_id"], "cam_id", path, where) - 1
            outsiders = entry["outsiders"]
        except (KeyError, TypeError):
            raise DataError("entry needs cam_id and outsiders", path, where) from None
        if not 0 <= cam < n_views:
            raise DataError(f"cam_id {cam + 1} outside 1..{n_views}", path, where)
        if not isinstance(outsiders, list):
            raise DataError("outsiders must be a list", path, where)
        for k, o in enumerate(outsiders):
            parsed = _outsider(o, k, unit, path, f"{where}, outsider {k}")
            if parsed is None:
                continue
            local_id, uv, pt, box = parsed
            p = next((q for q in people if q["boxes"][cam] is None
                      and np.linalg.norm(q["world_points"][q["first"]][:2] - pt[:2]) <= merge_radius), None)
            if p is None:
                p = {"id": len(people), "first": cam, "boxes": [None] * n_views, "local_ids": [None] * n_views,
                     "standing_points": [None] * n_views, "world_points": [None] * n_views}
                people.append(p)
            p["boxes"][cam] = box
            p["local_ids"][cam] = local_id
            p["standing_points"][cam] = uv
            p["world_points"][cam] = pt
    return people


def _outsider(o, index: int, unit: float, path: Path, w: str):
    """(local id, standing point or None, world point (3,) metres, box) of one outsider record
    (``index``: its place in the camera's list, the id when it has no ``outside_id``); None for
    a record whose box is (-1, -1, -1, -1), which MvCHM's loader skips before reading more."""
    try:
        box = (float(o["xmin"]), float(o["ymin"]), float(o["xmax"]), float(o["ymax"]))
        if box == (-1.0, -1.0, -1.0, -1.0):
            return None
        local_id = int(o.get("outside_id", index))
        uv = o.get("2d", o.get("standing_point_2d"))
        xyz = o.get("3d", o.get("standing_point_world"))
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError):
        raise DataError("outsider needs xmin, ymin, xmax, ymax (and a numeric outside_id if any)", path, w) from None
    if not isinstance(xyz, list) or len(xyz) < 2:
        raise DataError('outsider needs a "3d" (or "standing_point_world") point', path, w)
    try:
        pt = np.zeros(3)
        pt[: min(3, len(xyz))] = np.asarray(xyz[:3], dtype=np.float64) * unit
        uv = None if uv is None else (float(uv[0]), float(uv[1]))
    except (TypeError, ValueError, IndexError, KeyError, OverflowError):
        raise DataError("outsider points must be numeric", path, w) from None
    if not np.isfinite(pt).all():
        raise DataError("outsider world point is not finite", path, w)
    return local_id, uv, pt, box
