"""Boards (one per dataset protocol), the quoted table, and whether a run fits a board.

``leaderboard/boards.json`` defines each board: dataset, split, the number of test frames, the
matching radius, the compatibility modes accepted, the mask (by the sha256 of its file) and the
mask modes accepted; a collection board (``"dataset": "collection"``) its ``collection`` object
instead of a frame range and a mask (:mod:`mvbench.leaderboard.collection`).
``leaderboard/published.csv`` holds quoted numbers, one row per (board, method). An :class:`Entry` is one row of the rendered leaderboard, quoted or computed.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mvbench.errors import FormatError, UsageError
from mvbench.fileio import sha256_file
from mvbench.datasets.kinds import dataset_aliases
from mvbench.evaluation.metrics import BOARD_METRICS
from mvbench.leaderboard.collection import CollectionSpec, collection_mismatches, collection_spec, kind_mismatch
from mvbench.leaderboard.records import MODES, Run, n_frames, read_json
from mvbench.leaderboard.text import one_line

BOARDS_FORMAT = "mvbench-leaderboard-boards/1"
PUBLISHED_COLUMNS = ("board", "method", "MODA", "MODP", "precision", "recall", "dataset", "split",
                     "mask", "table_column", "provenance", "source", "cite_key", "citation", "note")

#: spellings of dataset names seen in the wild -> mvbench kind (from the kinds registry)
DATASET_ALIASES = dataset_aliases()


def normalise_dataset(name: Any) -> str | None:
    """mvbench kind for a dataset name or folder path ('Wildtrack_dataset' -> 'wildtrack')."""
    if not isinstance(name, str) or not name.strip():
        return None
    s = name.strip().rstrip("/").lower()
    if s in DATASET_ALIASES:
        return DATASET_ALIASES[s]
    base = s.replace("\\", "/").rsplit("/", 1)[-1]
    return DATASET_ALIASES.get(base, base)


@dataclass(frozen=True)
class MaskSpec:
    id: str
    description: str
    sha256: tuple[str, ...]


@dataclass(frozen=True)
class Board:
    id: str
    title: str
    dataset: str
    split: str
    frames: int
    frame_range: tuple[int, int] | None       # None on a collection board (each sequence has its own)
    radius_m: float
    modes: tuple[str, ...]
    mask: str | None
    mask_modes: tuple[str, ...]
    description: str
    gt_sha256: tuple[str, ...] = ()
    collection: CollectionSpec | None = None   # a board of a collection of sequences (GMVD)

    def data(self) -> dict:
        """Plain data of the board for the rendering's hash (a one-dataset board's as before
        collection boards existed, so its renderings keep their bytes)."""
        from dataclasses import asdict
        d = dict(self.__dict__)
        if self.collection is None:
            del d["collection"]
        else:
            d["collection"] = asdict(self.collection)
        return d


@dataclass(frozen=True)
class BoardSet:
    boards: tuple[Board, ...]
    masks: dict[str, MaskSpec]
    path: Path
    #: sha256 of published.csv as reviewed (boards.json ``published_sha256``); see :func:`load_published`
    published_sha256: str | None = None

    def get(self, board_id: str) -> Board:
        for b in self.boards:
            if b.id == board_id:
                return b
        raise UsageError(f"no board {board_id!r}; boards: {', '.join(b.id for b in self.boards)}", self.path)

    def ids(self) -> list[str]:
        return [b.id for b in self.boards]


def load_boards(board_dir: Path) -> BoardSet:
    """Read ``<board_dir>/boards.json``."""
    path = Path(board_dir) / "boards.json"
    if not path.exists():
        raise UsageError("no boards.json here: not a leaderboard folder", path,
                         hint="run from the mvbench repository root or pass --board-dir")
    raw = read_json(path)
    if not isinstance(raw, dict) or raw.get("format") != BOARDS_FORMAT:
        raise FormatError(f"expected an object with format {BOARDS_FORMAT!r}", path)
    masks = {}
    for mid, m in (raw.get("masks") or {}).items():
        masks[mid] = MaskSpec(mid, m.get("description", ""), tuple(sorted(m.get("sha256") or ())))
    boards = []
    for i, b in enumerate(raw.get("boards") or []):
        try:
            coll = collection_spec(b, b.get("id"), path)
            board = Board(id=b["id"], title=b["title"], dataset=b["dataset"], split=b["split"],
                          frames=int(b["frames"]), frame_range=None if coll else tuple(b["frame_range"]),
                          radius_m=float(b["radius_m"]), modes=tuple(b["modes"]), mask=b.get("mask"),
                          mask_modes=tuple(b.get("mask_modes") or ()), description=b.get("description", ""),
                          gt_sha256=tuple(sorted(b.get("gt_sha256") or ())), collection=coll)
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise FormatError(f"board {i}: missing or bad field {e}", path) from None
        if board.mask is not None and board.mask not in masks:
            raise FormatError(f"board {board.id!r} names mask {board.mask!r}, which 'masks' does not define", path)
        if any(m not in MODES for m in board.modes):
            raise FormatError(f"board {board.id!r}: modes must be among {MODES}", path)
        boards.append(board)
    if len({b.id for b in boards}) != len(boards):
        raise FormatError("board ids are not unique", path)
    pin = raw.get("published_sha256")
    if pin is not None and not isinstance(pin, str):
        raise FormatError("'published_sha256' should be the sha256 of published.csv", path)
    return BoardSet(tuple(boards), masks, path, pin)


# ---------------------------------------------------------------------------------------------
# entries
# ---------------------------------------------------------------------------------------------
@dataclass
class Entry:
    """One row of the leaderboard. Metrics and CIs in percent; None = not reported."""

    board: str
    method: str
    provenance: str                       # 'quoted' | 'computed'
    metrics: dict[str, float | None]
    mode: str                             # 'paper' for quoted rows, else strict/pyeval/matlab
    mask: str | None
    citation: str = ""
    cite_key: str = ""
    source: str = ""
    note: str = ""
    ci: dict[str, tuple[float, float]] = field(default_factory=dict)
    counts: dict[str, int] | None = None
    frames: int | None = None
    run: Run | None = None
    inputs: str = "images"                # what the method was given (see leaderboard.rows)
    also: tuple[str, ...] = ()            # further run files with identical numbers (other modes)
    beside: dict | None = None            # a collection board: {"figure", "MODA", "ci"} of the other figure

    def value(self, metric: str) -> float | None:
        return self.metrics.get(metric)

    def as_dict(self) -> dict:
        """Plain data (what the rendering depends on) for hashing and for the HTML page."""
        d = {k: getattr(self, k) for k in ("board", "method", "provenance", "metrics", "mode", "mask",
                                           "citation", "cite_key", "source", "note", "counts", "frames",
                                           "inputs")}
        if self.also:
            d["also"] = list(self.also)
        if self.beside is not None:
            d["beside"] = self.beside
        d["ci"] = {k: list(v) for k, v in sorted(self.ci.items())}
        if self.run is not None:
            d["run"] = {"name": self.run.name, "sha256": self.run.record["sha256"]}
        return d


def _number(text: str, where: str, path: Path, line: int) -> float | None:
    text = text.strip()
    if text in ("", "-", "–"):
        return None
    try:
        v = float(text)
    except ValueError:
        raise FormatError(f"{where}: {text!r} is not a number", path, line) from None
    if not math.isfinite(v) or v > 100:
        raise FormatError(f"{where}: {v} is not a percentage", path, line)
    return v


def load_published(board_dir: Path, boards: BoardSet) -> list[Entry]:
    """Quoted rows of ``<board_dir>/published.csv``; every row's board must exist."""
    path = Path(board_dir) / "published.csv"
    if not path.exists():
        return []
    from mvbench.fileio import read_text
    got = sha256_file(path)
    if got != boards.published_sha256:
        raise FormatError(f"published.csv hashes to {short_hash(got)}, but boards.json pins "
                          f"{short_hash(boards.published_sha256)}: a quoted number or its source changed",
                          path, hint="a quoted row changes only with its source (tests/test_leaderboard.py compares "
                                     "the table with the paper) and a reviewed edit of boards.json's published_sha256")
    with io.StringIO(read_text(path, "published.csv"), newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in PUBLISHED_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise FormatError(f"missing column(s) {', '.join(missing)}", path, 1)
        out, seen = [], set()
        for line, row in enumerate(reader, start=2):
            board = boards.get(row["board"]) if row["board"] in boards.ids() else None
            if board is None:
                raise FormatError(f"unknown board {row['board']!r}", path, line)
            if row["provenance"] != "quoted":
                raise FormatError(f"provenance is {row['provenance']!r}; published.csv holds quoted "
                                  "numbers only (computed runs go in runs/)", path, line)
            key = (row["board"], row["method"])
            if key in seen:
                raise FormatError(f"duplicate row for {row['method']!r} on {row['board']!r}", path, line)
            seen.add(key)
            mask = row["mask"] if row["mask"] not in ("", "none") else None
            if mask != board.mask:
                raise FormatError(f"mask {row['mask']!r} differs from board {board.id!r}'s mask "
                                  f"{board.mask or 'none'!r}", path, line)
            for col in ("method", "source", "cite_key", "citation", "note", "table_column"):
                one_line(row[col] or "", f"line {line}: column {col!r}", path)
            for col in ("source", "citation"):
                if not (row[col] or "").strip():
                    raise FormatError(f"quoted row {row['method']!r} on {row['board']!r} has no {col}: every quoted "
                                      "number names where it was copied from", path, line)
            # a column of a metric added after published.csv was written may be absent: not quoted
            metrics = {m: _number(row.get(m) or "", m, path, line) for m in BOARD_METRICS}
            out.append(Entry(board=board.id, method=row["method"], provenance="quoted", metrics=metrics,
                             mode="paper", mask=mask, citation=row["citation"], cite_key=row["cite_key"],
                             source=row["source"], note=row["note"], inputs=row.get("inputs") or "images"))
    return out


def _run_metrics(m: dict) -> dict:
    """The board's metrics of a verified method record; one the record lacks (added to the
    metric table after it was written) comes from its verified counts where they give it."""
    from mvbench.evaluation.metrics import metric_table
    from mvbench.leaderboard.derived import record_metric

    out = {}
    for entry in metric_table("detection"):
        if not entry.board:
            continue
        v = m["metrics"][entry.name] if entry.name in m["metrics"] else record_metric(entry, m["counts"])
        out[entry.name] = None if v is None else float(v)
    return out


def run_entry(run: Run, board: Board | None = None) -> Entry:
    """The leaderboard row of a verified run (on a collection ``board``: its ranking figure, and
    the MODA of the other figure beside it)."""
    m, rec, s = run.method, run.record, run.settings
    ci = {k: (float(v[0]), float(v[1])) for k, v in (m.get("ci") or {}).items()
          if k in BOARD_METRICS and None not in v}
    metrics, beside = _run_metrics(m), None
    if board is not None and board.collection is not None:
        from mvbench.leaderboard.collection import figures
        metrics, ci, beside = figures(m, board.collection.rank)
        if board.collection.rank == "pooled":
            metrics = _run_metrics(m)
    frames = n_frames(m)
    return Entry(board=run.board, method=rec["method"]["name"], provenance="computed",
                 metrics=metrics, mode=s["compat"], beside=beside,
                 mask=mask_label(s), citation=rec["method"].get("citation", ""), cite_key="",
                 source=f"runs/{run.name}.json", note=rec["method"].get("note", ""), ci=ci,
                 counts={k: int(m["counts"][k]) for k in ("TP", "FP", "FN", "N_gt", "N_pred")},
                 frames=frames, run=run, inputs=rec["method"].get("inputs") or "not stated")


# ---------------------------------------------------------------------------------------------
# does a result fit a board?
# ---------------------------------------------------------------------------------------------
def _no_mask(value: Any) -> bool:
    return value in (None, False, "", "none", "None") or (isinstance(value, dict) and not value)


def mask_label(settings: dict) -> str | None:
    """Short description of the mask a result was scored with (None when unmasked)."""
    mask = settings.get("mask")
    if _no_mask(mask):
        return None
    if isinstance(mask, dict):
        for key in ("name", "id", "path", "file"):
            if isinstance(mask.get(key), str):
                return Path(mask[key]).name if key in ("path", "file") else mask[key]
        return "mask"
    return Path(str(mask)).name


def mask_hashes(result: dict, base: Path | None = None) -> set[str]:
    """Every sha256 a result records for its mask (and of the mask file when it is on disk)."""
    settings = result.get("settings", {})
    found: set[str] = set()

    def walk(obj, under_mask: bool):
        if isinstance(obj, dict):
            for k, v in obj.items():
                inside = under_mask or "mask" in k.lower()
                if isinstance(v, str) and inside and "sha256" in k.lower():
                    found.add(v.lower())
                elif isinstance(v, str) and inside and k.lower() in ("path", "file", "mask") and base is not None:
                    _hash_if_file(v)
                else:
                    walk(v, inside)

    def _hash_if_file(p: str):
        p = _expanded(p)
        for cand in (Path(p), (base / p) if base else None):
            if cand is not None and cand.is_file():
                found.add(sha256_file(cand))
                return

    walk(settings, False)
    walk({k: v for k, v in result.items() if k.startswith("mask")}, True)
    if isinstance(settings.get("mask"), str):
        _hash_if_file(settings["mask"])
        fp = mask_fingerprint(settings["mask"], settings.get("mask_grid"), base)
        if fp:
            found.add(fp)
    return found


def _expanded(recorded: str) -> str:
    """``$MVBENCH_DATA/...`` expanded when the variable is set (else as recorded: not on disk)."""
    from mvbench.datasets.datapaths import data_dir, expand_data_path, names_data_dir
    return expand_data_path(recorded) if names_data_dir(recorded) and data_dir() is not None else recorded


def mask_fingerprint(path: str, grid_spec: Any = None, base: Path | None = None) -> str | None:
    """Content hash of a mask file (its grid origin/cell/shape + cells), None if it cannot be read.

    The same cells give the same fingerprint whether stored as MvCHM's ``n_mask.npy`` or as an
    mvbench ``.mask.json`` + ``.npy``.
    """
    import hashlib

    import numpy as np

    from mvbench.errors import MvbenchError
    from mvbench.masks.maskfile import load_mask

    path = _expanded(path)
    for cand in (Path(path), (base / path) if base else None):
        if cand is None or not cand.is_file():
            continue
        try:
            m = load_mask(cand, grid_spec)
        except MvbenchError:
            return None
        g = m.grid
        head = json.dumps({"origin": [float(g.origin[0]), float(g.origin[1])], "cell": float(g.cell),
                           "shape": [g.nx, g.ny]}, sort_keys=True).encode()
        return hashlib.sha256(head + b"\n" + np.ascontiguousarray(m.array, dtype=bool).tobytes()).hexdigest()
    return None


def board_mismatches(board: Board, boards: BoardSet, result: dict, method: dict,
                     mask_found: set[str], frames_seen: dict | None = None) -> list[str]:
    """Why ``method`` of ``result`` may not go on ``board`` (empty list: it fits).

    ``mask_found``: the mask hashes verified for the result (see :func:`mask_hashes`).
    ``frames_seen``: {"first", "last", "count"} of the prediction file's frames (read by ``add``);
    needed in pyeval/matlab modes, which score the predicted frames rather than a named split.
    """
    s = result["settings"]
    other_kind = kind_mismatch(board, result)
    if other_kind:
        return [other_kind]
    if board.collection is not None:
        return collection_mismatches(board, result, method, frames_seen)
    why = []
    ds = normalise_dataset(s.get("dataset")) or normalise_dataset(result.get("gt", {}).get("dataset"))
    if ds != board.dataset:
        why.append(f"dataset is {s.get('dataset')!r}, the board's is {board.dataset!r}")
    if s.get("compat") == "strict" or s.get("compat") not in MODES:
        if s.get("split") != board.split:
            why.append(f"split is {s.get('split')!r}, the board's is {board.split!r}")
    elif frames_seen is None:
        why.append(f"mode {s.get('compat')!r} scores the predicted frames, and they could not be read to "
                   f"check that they are the board's {board.split} frames (is the prediction file on disk?)")
    elif (frames_seen["first"] < board.frame_range[0] or frames_seen["last"] > board.frame_range[1]):
        why.append(f"predicted frames {frames_seen['first']}..{frames_seen['last']} are not within the board's "
                   f"{board.split} frames {board.frame_range[0]}..{board.frame_range[1]}")
    if s.get("compat") not in board.modes:
        why.append(f"mode is {s.get('compat')!r}, the board accepts {', '.join(board.modes)}")
    if abs(float(s.get("radius", -1)) - board.radius_m) > 1e-9:
        why.append(f"radius is {s.get('radius')} m, the board's is {board.radius_m} m")
    if board.mask is None:
        if not _no_mask(s.get("mask")):
            why.append(f"scored with mask {mask_label(s)!r}, the board uses no mask")
    else:
        spec = boards.masks[board.mask]
        if _no_mask(s.get("mask")):
            why.append(f"scored without a mask, the board uses the {board.mask!r} mask")
        elif not mask_found:
            why.append(f"mask {mask_label(s)!r} cannot be verified as the board's {board.mask!r} mask: "
                       "its file is not found here and the result records no sha256 of it")
        elif not (set(mask_found) & set(spec.sha256)):
            why.append(f"mask {mask_label(s)!r} is not the board's {board.mask!r} mask "
                       f"(sha256 {short_hash(spec.sha256[0])})")
        if not _no_mask(s.get("mask")) and s.get("mask_mode") not in board.mask_modes:
            why.append(f"mask mode is {s.get('mask_mode')!r}, the board accepts {', '.join(board.mask_modes)}")
    return why + gt_and_frames_mismatches(board, result.get("gt", {}).get("sha256"), method)


def gt_and_frames_mismatches(board: Board, gt_sha, method: dict) -> list[str]:
    """Why a method's ground truth (its sha256) or number of scored frames is not the board's."""
    why = []
    if board.gt_sha256 and gt_sha not in board.gt_sha256:
        why.append(f"ground truth sha256 {short_hash(gt_sha)} is not one the board accepts "
                   f"({', '.join(short_hash(h) for h in board.gt_sha256)})")
    frames = n_frames(method)
    if frames != board.frames:
        why.append(f"{frames} frames scored, the board's split has {board.frames}")
    return why


def short_hash(h: Any) -> str:
    """The first 12 hex digits of a sha256 and an ellipsis (repr of anything else)."""
    return h[:12] + "…" if isinstance(h, str) and len(h) > 12 else repr(h)
