"""Per-view 2D detection files (boxes in image pixels) and the annotation oracle.

One table travels everywhere: a DataFrame with the columns ``frame, view, xmin, ymin, xmax, ymax,
score`` (``frame`` = the dataset's own frame number, ``view`` = 0-based camera index as in the
annotations' ``viewNum``, box corners in pixels of the dataset's own images, x right, y down).

Files, read by :func:`read_detections2d` and written by :func:`write_detections2d`:

- ``csv``: that exact header, one box per line.
- ``json`` (mvbench): ``{"format": "mvbench-detections2d", "version": 1, "detections": [{frame,
  view, xmin, ymin, xmax, ymax, score}, ...]}``; a bare list of such objects is read too.
- ``coco``: COCO results (``[{image_id, category_id, bbox: [x, y, w, h], score}, ...]``), with a
  mapping from image to (frame, view): a COCO dataset JSON (``images: [{id, file_name}]``, file
  names like ``C3/00000005.png``), a CSV ``image_id,frame,view`` / ``file_name,frame,view``, or a
  JSON object ``{image_id_or_file_name: [frame, view]}``. A COCO dataset JSON with both ``images``
  and ``annotations`` is read on its own.

:func:`detections_from_annotations` is the oracle: the annotated boxes, optionally with the
outside people's boxes and a seeded noise model (jitter in px, miss probability, false boxes).
"""
from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mvbench.errors import FormatError, UsageError
from mvbench.fileio import check_line_lengths, read_text, write_text

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

BOX = ("xmin", "ymin", "xmax", "ymax")  #: the box columns, pixels
COLUMNS = ("frame", "view", *BOX, "score")
MAX_FRAME = 2 ** 31 - 1  #: frame numbers and views above this are an error (they would not fit an int32)
FORMATS = ("csv", "json", "coco")  #: what the reader reads
WRITE_FORMATS = ("csv", "json")  #: what the writer writes
JSON_FORMAT_TAG = "mvbench-detections2d"
JSON_VERSION = 1


# ---- the table -------------------------------------------------------------------------------
def empty_detections2d() -> "pd.DataFrame":
    """A detections table with no rows (and the right dtypes)."""
    import pandas as pd
    return pd.DataFrame({"frame": np.zeros(0, np.int64), "view": np.zeros(0, np.int64),
                         **{c: np.zeros(0) for c in BOX}, "score": np.zeros(0)})


def detections_table(frame, view, boxes, score) -> "pd.DataFrame":
    """A detections table from arrays: frames (n,), views (n,), boxes (n, 4) px, scores (n,)."""
    import pandas as pd
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return pd.DataFrame({"frame": np.asarray(frame, np.int64).reshape(-1),
                         "view": np.asarray(view, np.int64).reshape(-1),
                         "xmin": boxes[:, 0], "ymin": boxes[:, 1], "xmax": boxes[:, 2], "ymax": boxes[:, 3],
                         "score": np.asarray(score, np.float64).reshape(-1)})


def validate_detections2d(df: "pd.DataFrame", n_views: int | None = None, path=None,
                          first_line: int | None = None) -> "pd.DataFrame":
    """Check a detections table and return it with canonical dtypes, sorted by (frame, view).

    Raises FormatError naming ``path`` and the offending row (``first_line`` = file line of row 0;
    None names it "detection i") for non-numeric or non-finite values, non-integer frame/view, views outside 0..n_views-1, or
    boxes with xmax <= xmin or ymax <= ymin. Extra columns are kept.
    """
    import pandas as pd
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise FormatError(f"detections need the columns {', '.join(COLUMNS)}; missing {', '.join(missing)}", path)
    out = df.copy()
    num = {c: pd.to_numeric(out[c], errors="coerce").to_numpy(dtype=np.float64) for c in COLUMNS}
    bad = np.zeros(len(out), bool)
    for c in COLUMNS:
        bad |= ~np.isfinite(num[c])

    def fail(mask, what):
        i = int(np.flatnonzero(mask)[0])
        raise FormatError(what, path, first_line + i if first_line is not None else f"detection {i}")

    if bad.any():
        fail(bad, "frame, view, xmin, ymin, xmax, ymax and score must be finite numbers")
    for c in ("frame", "view"):
        nonint = num[c] != np.round(num[c])
        if nonint.any():
            fail(nonint, f"{c} must be an integer")
    if (num["frame"] < 0).any():
        fail(num["frame"] < 0, "frame must be >= 0")
    if (num["frame"] > MAX_FRAME).any():
        fail(num["frame"] > MAX_FRAME, f"frame must be <= {MAX_FRAME}")
    vbad = (num["view"] < 0) | (num["view"] > MAX_FRAME)
    if n_views is not None:
        vbad |= num["view"] >= n_views
    if vbad.any():
        fail(vbad, "view must be a 0-based camera index" + (f" in 0..{n_views - 1}" if n_views else ""))
    degenerate = (num["xmax"] <= num["xmin"]) | (num["ymax"] <= num["ymin"])
    if degenerate.any():
        fail(degenerate, "box needs xmax > xmin and ymax > ymin (pixels)")
    out["frame"] = num["frame"].astype(np.int64)
    out["view"] = num["view"].astype(np.int64)
    for c in BOX + ("score",):
        out[c] = num[c]
    extra = [c for c in out.columns if c not in COLUMNS]
    out = out[list(COLUMNS) + extra]
    return out.sort_values(["frame", "view"], kind="mergesort").reset_index(drop=True)


def box_iou(a, b) -> np.ndarray:
    """IoU matrix (n, m) between boxes a (n, 4) and b (m, 4), each (xmin, ymin, xmax, ymax) px."""
    a = np.asarray(a, np.float64).reshape(-1, 4)
    b = np.asarray(b, np.float64).reshape(-1, 4)
    iw = np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0])
    ih = np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1])
    inter = np.clip(iw, 0, None) * np.clip(ih, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return iou


def clip_boxes(boxes, image_size) -> np.ndarray:
    """Boxes (n, 4) clipped to the image [0, w] x [0, h] (pixels)."""
    w, h = image_size
    b = np.array(boxes, dtype=np.float64).reshape(-1, 4)
    b[:, [0, 2]] = np.clip(b[:, [0, 2]], 0, w)
    b[:, [1, 3]] = np.clip(b[:, [1, 3]], 0, h)
    return b


# ---- reading ---------------------------------------------------------------------------------
def _guess_format(path: Path, head: str) -> str:
    suffix = path.suffix.lower()
    if suffix in (".csv", ".txt"):
        return "csv"
    if suffix == ".json":
        s = head.lstrip()
        if s.startswith("[") and re.search(r'"(image_id|bbox)"', head):
            return "coco"
        if s.startswith("{") and '"images"' in head and '"annotations"' in head and JSON_FORMAT_TAG not in head:
            return "coco"
        return "json"
    raise FormatError(f"cannot tell the detections format from the suffix {suffix!r}", path,
                      hint="name the file .csv or .json, or pass the format (csv, json, coco)")


def _check_read_options(fmt, category, image_offset, min_score) -> None:
    if fmt is not None and str(fmt).lower() not in FORMATS:
        raise UsageError(f"unknown detections format {fmt!r}", hint="use csv, json or coco")
    for name, v in (("category", category), ("image_offset", image_offset)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer))):
            raise UsageError(f"{name} must be an integer, got {v!r}")
    if min_score is not None and (isinstance(min_score, bool) or not isinstance(min_score, (int, float, np.number))
                                  or min_score != min_score):
        raise UsageError(f"min_score must be a number, got {min_score!r}")


def read_detections2d(path, fmt: str | None = None, mapping=None, n_views: int | None = None,
                      category: int | None = 1, image_offset: int = 0,
                      min_score: float | None = None) -> "pd.DataFrame":
    """Read a 2D detections file -> DataFrame[frame, view, xmin, ymin, xmax, ymax, score] (px).

    ``fmt``: 'csv', 'json' or 'coco' (default: from the suffix and content). ``mapping``: for COCO
    results, the file mapping image ids / names to (frame, view) (see the module docstring).
    ``n_views`` checks view indices; ``category`` keeps only that COCO category_id (None: all);
    ``image_offset``: image number = frame + offset, for frames parsed from COCO file names;
    ``min_score`` drops boxes below it. Sorted by (frame, view), file order within.
    """
    path = Path(path)
    _check_read_options(fmt, category, image_offset, min_score)
    text = read_text(path, "detections file")
    fmt = (fmt or _guess_format(path, text[:4096])).lower()
    if fmt not in FORMATS:
        raise UsageError(f"unknown detections format {fmt!r}", hint="use csv, json or coco")
    if fmt == "csv":
        check_line_lengths(text, path, "a CSV row")
        df, first = _read_csv(path, text), 2
    elif fmt == "json":
        df, first = _read_json(path, text), None
    else:
        df, first = _read_coco(path, text, mapping, category, image_offset), None
    df = validate_detections2d(df, n_views, path, first)
    if min_score is not None:
        df = df[df["score"] >= float(min_score)].reset_index(drop=True)
    return df


def _read_csv(path: Path, text: str) -> "pd.DataFrame":
    import pandas as pd
    lines = text.splitlines()
    if not lines or not lines[0].strip():
        raise FormatError("empty file; expected the header " + ",".join(COLUMNS), path, 1)
    header = [h.strip() for h in lines[0].lstrip("\ufeff").split(",")]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise FormatError(f"header must name {','.join(COLUMNS)} (missing {', '.join(missing)})", path, 1)
    try:
        rows = list(csv.reader(io.StringIO(text.lstrip("\ufeff"))))[1:]
    except csv.Error as e:  # e.g. a field over the csv module's size limit
        raise FormatError(f"cannot read as CSV ({e})", path)
    for i, r in enumerate(rows):
        if r and len(r) != len(header):
            raise FormatError(f"has {len(r)} fields, the header has {len(header)}", path, i + 2)
    if any(not r for r in rows):  # blank lines: keep line numbers right by rejecting them loudly
        i = next(i for i, r in enumerate(rows) if not r)
        if any(rows[i:]):
            raise FormatError("blank line inside the file", path, i + 2)
        rows = rows[:i]
    df = pd.DataFrame(rows, columns=header)
    return df[list(COLUMNS) + [c for c in header if c not in COLUMNS]]


def _records(path: Path, items, where: str) -> "pd.DataFrame":
    import pandas as pd
    if not isinstance(items, list):
        raise FormatError(f"{where} must be a list of detection objects", path)
    cols = {c: [] for c in COLUMNS}
    for i, d in enumerate(items):
        if not isinstance(d, dict):
            raise FormatError("detection is not an object", path, f"detection {i}")
        for c in COLUMNS:
            if c not in d and c != "score":
                raise FormatError(f"detection has no {c!r}", path, f"detection {i}")
            v = d.get(c, 1.0)
            if not _is_number(v):
                raise FormatError(f"detection's {c} must be a number, got {v!r}"[:160], path, f"detection {i}")
            cols[c].append(v)
    return pd.DataFrame(cols) if items else empty_detections2d()


def _load_json(path: Path, text: str):
    from mvbench.fileio import parse_json

    return parse_json(text, path)


def _is_number(v) -> bool:
    """A JSON number (booleans and numeric strings are not)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _int_field(v, what: str, path, where) -> int:
    """A JSON integer (an integral float too) in 0..MAX_FRAME, else FormatError naming ``where``."""
    if not _is_number(v) or v != v or v in (float("inf"), float("-inf")) or int(v) != v or not 0 <= v <= MAX_FRAME:
        raise FormatError(f"{what} must be an integer in 0..{MAX_FRAME}, got {v!r}"[:160], path, where)
    return int(v)


def _read_json(path: Path, text: str) -> "pd.DataFrame":
    data = _load_json(path, text)
    if isinstance(data, dict):
        if "detections" not in data:
            raise FormatError('mvbench 2D detections JSON needs a "detections" list', path)
        if data.get("format", JSON_FORMAT_TAG) != JSON_FORMAT_TAG:
            raise FormatError(f"format is {data.get('format')!r}, expected {JSON_FORMAT_TAG!r}"[:160], path)
        if data.get("version", JSON_VERSION) != JSON_VERSION or isinstance(data.get("version"), bool):
            raise FormatError(f"unknown version {data.get('version')!r} (this mvbench reads version "
                              f"{JSON_VERSION})"[:160], path, hint="upgrade mvbench")
        return _records(path, data["detections"], '"detections"')
    return _records(path, data, "the file")


_IMAGE_NAME = re.compile(r"C(\d+)[/\\_-]+(?:.*?)(\d+)\.(?:png|jpe?g)$", re.IGNORECASE)


def frame_view_from_name(name: str, image_offset: int = 0) -> tuple[int, int] | None:
    """(frame, view) from an image name laid out as the datasets do (``.../C<k>/<number>.png``):
    view = k - 1, frame = number - image_offset; None when the name does not look like that."""
    m = _IMAGE_NAME.search(str(name).replace("\\", "/"))
    if not m or len(m.group(1)) > 9 or len(m.group(2)) > 18:  # no frame or camera has that many digits
        return None
    return int(m.group(2)) - int(image_offset), int(m.group(1)) - 1


def _mapping_csv(path: Path, text: str) -> dict:
    try:
        rows = list(csv.reader(io.StringIO(text.lstrip("\ufeff"))))
    except csv.Error as e:
        raise FormatError(f"cannot read the mapping as CSV ({e})", path)
    if not rows:
        raise FormatError("empty mapping file", path, 1)
    head = [h.strip() for h in rows[0]]
    key = "image_id" if "image_id" in head else "file_name" if "file_name" in head else None
    if key is None or "frame" not in head or "view" not in head:
        raise FormatError("mapping CSV needs the header image_id,frame,view or file_name,frame,view", path, 1)
    ki, fi, vi = head.index(key), head.index("frame"), head.index("view")
    out = {}
    for i, r in enumerate(rows[1:], start=2):
        if not r:
            continue
        try:
            k = int(r[ki]) if key == "image_id" else r[ki].strip()
            fv = (int(r[fi]), int(r[vi]))
        except (ValueError, IndexError):
            raise FormatError("mapping row needs a key and integer frame, view", path, i)
        out[k] = (_int_field(fv[0], "frame", path, i), _int_field(fv[1], "view", path, i))
    return out


def read_coco_mapping(path, image_offset: int = 0) -> dict:
    """Image id or file name -> (frame, view), from a COCO dataset JSON, a CSV
    ``image_id|file_name,frame,view`` or a JSON object ``{key: [frame, view]}``. Keys are kept as
    given (int ids and str names both)."""
    path = Path(path)
    text = read_text(path, "image mapping")
    if path.suffix.lower() == ".csv":
        return _mapping_csv(path, text)
    data = _load_json(path, text)
    if isinstance(data, dict) and "images" in data:
        return _mapping_from_images(path, data["images"], image_offset)
    if isinstance(data, dict):
        out = {}
        for k, v in data.items():
            where = f"entry {k[:40]!r}"
            if isinstance(v, dict) and "frame" in v and "view" in v:
                f, w = v["frame"], v["view"]
            elif isinstance(v, list) and len(v) >= 2:
                f, w = v[0], v[1]
            else:
                raise FormatError("mapping entry must be [frame, view] or {frame, view}", path, where)
            out[int(k) if re.fullmatch(r"-?\d{1,18}", k) else k] = (_int_field(f, "frame", path, where),
                                                                     _int_field(w, "view", path, where))
        return out
    raise FormatError("mapping JSON must be a COCO dataset (with images) or {key: [frame, view]}", path)


def _mapping_from_images(path: Path, images, image_offset: int) -> dict:
    out = {}
    if not isinstance(images, list):
        raise FormatError('"images" must be a list', path)
    for i, im in enumerate(images):
        where = f"image {i}"
        if not isinstance(im, dict) or "id" not in im:
            raise FormatError("image entry needs an id", path, where)
        iid, name = im["id"], im.get("file_name", "")
        if not (_is_number(iid) or isinstance(iid, str)) or not isinstance(name, str):
            raise FormatError("image id must be a number or a string, file_name a string", path, where)
        if "frame" in im and "view" in im:
            fv = (_int_field(im["frame"], "frame", path, where), _int_field(im["view"], "view", path, where))
        else:
            fv = frame_view_from_name(name, image_offset)
            if fv is None:
                raise FormatError(f"cannot read (frame, view) from file_name {name[:80]!r}", path, where,
                                  hint="name images C<k>/<frame>.png, or add frame and view to each image")
        out[iid] = fv
        if name:
            out[name] = fv
    return out


def _coco_items(path: Path, text: str, mapping, image_offset: int):
    """(the COCO detections list, image -> (frame, view) table or None)."""
    data = _load_json(path, text)
    if isinstance(data, dict) and "annotations" in data and "images" in data:
        if not isinstance(data["annotations"], list):
            raise FormatError('"annotations" must be a list', path)
        return data["annotations"], _mapping_from_images(path, data["images"], image_offset)
    if not isinstance(data, list):
        raise FormatError("COCO detections must be a results list or a dataset with images and annotations", path)
    if mapping is None or isinstance(mapping, dict):
        return data, mapping
    return data, read_coco_mapping(mapping, image_offset)


def _coco_frame_view(iid, table, image_offset: int, path, where):
    fv = None
    if not (_is_number(iid) or isinstance(iid, str)):
        raise FormatError("image_id must be a number or a string", path, where)
    if table is not None:
        fv = table.get(iid)
        if fv is None and isinstance(iid, str) and iid.isdigit() and len(iid) < 19:
            fv = table.get(int(iid))
    if fv is None and isinstance(iid, str):
        fv = frame_view_from_name(iid, image_offset)
    if fv is None:
        raise FormatError(f"no (frame, view) for image_id {iid!r}"[:160], path, where,
                          hint="pass an image mapping (COCO images JSON, CSV image_id,frame,view)")
    return fv


def _read_coco(path: Path, text: str, mapping, category, image_offset: int) -> "pd.DataFrame":
    items, table = _coco_items(path, text, mapping, image_offset)
    frames, views, boxes, scores = [], [], [], []
    for i, d in enumerate(items):
        where = f"detection {i}"
        if not isinstance(d, dict) or "bbox" not in d or "image_id" not in d:
            raise FormatError("COCO detection needs image_id and bbox", path, where)
        cat = d.get("category_id", category)
        if cat is not None and not _is_number(cat):
            raise FormatError("category_id must be a number", path, where)
        if category is not None and cat != int(category):
            continue
        fv = _coco_frame_view(d["image_id"], table, image_offset, path, where)
        bbox, score = d["bbox"], d.get("score", 1.0)
        if not (isinstance(bbox, list) and len(bbox) == 4 and all(_is_number(v) for v in bbox)):
            raise FormatError("bbox must be [x, y, width, height]", path, where)
        if not _is_number(score):
            raise FormatError("score must be a number", path, where)
        x, y, w, h = (float(v) for v in bbox)
        frames.append(fv[0])
        views.append(fv[1])
        boxes.append((x, y, x + w, y + h))
        scores.append(float(score))
    if not frames:
        return empty_detections2d()
    return detections_table(frames, views, boxes, scores)


# ---- writing ---------------------------------------------------------------------------------
def _num(x: float) -> str:
    """Shortest faithful text for a pixel value or score (at most 4 decimals)."""
    s = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def write_detections2d(path, df: "pd.DataFrame", fmt: str | None = None, force: bool = False) -> Path:
    """Write a detections table as 'csv' or mvbench 'json' (default: from the suffix), atomically;
    refuses to overwrite an existing file unless ``force``. Same table -> byte-identical file."""
    path = Path(path)
    fmt = (fmt or ("json" if path.suffix.lower() == ".json" else "csv")).lower()
    if fmt not in WRITE_FORMATS:
        raise UsageError(f"cannot write detections as {fmt!r}", hint="use csv or json")
    df = validate_detections2d(df)
    cols = [df[c].to_numpy() for c in COLUMNS]
    if fmt == "csv":
        lines = [",".join(COLUMNS)]
        for f, v, *rest in zip(*cols):
            lines.append(f"{int(f)},{int(v)}," + ",".join(_num(float(x)) for x in rest))
        return write_text(path, "\n".join(lines) + "\n", force)
    dets = []
    for f, v, *rest in zip(*cols):
        d = {"frame": int(f), "view": int(v)}
        d.update({c: float(_num(float(x))) for c, x in zip(COLUMNS[2:], rest)})
        dets.append(d)
    body = json.dumps({"format": JSON_FORMAT_TAG, "version": JSON_VERSION, "columns": list(COLUMNS),
                       "detections": dets}, indent=None, separators=(",", ":"))
    # one detection per line keeps diffs readable
    body = body.replace('{"frame"', '\n{"frame"')
    return write_text(path, body + "\n", force)


__all__ = ["BOX", "COLUMNS", "FORMATS", "WRITE_FORMATS", "read_detections2d", "write_detections2d", "validate_detections2d",
           "detections_from_annotations", "read_coco_mapping", "frame_view_from_name", "box_iou",
           "clip_boxes", "empty_detections2d"]

from mvbench.views.oracle import detections_from_annotations  # noqa: E402  (re-export)
