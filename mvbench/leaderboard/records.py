"""Leaderboard data: canonical hashing, validation of `mvbench eval --json` results, run files.

A *run file* (``leaderboard/runs/<name>.json``) wraps one method of one eval result::

    {"format": "mvbench-leaderboard-run/1", "name", "board",
     "method": {"result_name", "name", "citation", "note", "inputs"},
     "command", "source": {"file", "sha256"}, "verified": {"mask_sha256", "files"},
     "result": {... the eval JSON, byte-for-byte content ...},
     "result_sha256": sha256(canonical(result)),
     "sha256": sha256(canonical(run file without "sha256"))}

``canonical(obj)`` is ``json.dumps(obj, sort_keys=True, separators=(",", ":"),
ensure_ascii=False, allow_nan=False)`` encoded as UTF-8. Any edit to the result or to the
wrapper changes a hash and the file is refused on load.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mvbench.errors import FormatError
from mvbench.evaluation.metrics import COMPAT_MODES, METRICS, metric_table
from mvbench.leaderboard.derived import check_metrics

RUN_FORMAT = "mvbench-leaderboard-run/1"
COUNTS = ("TP", "FP", "FN", "N_gt", "N_pred")
MODES = COMPAT_MODES
NAME_RE = re.compile(r"^[a-z0-9][a-z0-9._-]{0,99}$")


def canonical_json(obj: Any) -> bytes:
    """The canonical UTF-8 JSON bytes that every leaderboard hash is taken over."""
    try:
        return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                          allow_nan=False).encode("utf-8")
    except ValueError as e:  # NaN / inf
        raise FormatError(f"not representable as strict JSON: {e}") from None


def sha256_json(obj: Any) -> str:
    return hashlib.sha256(canonical_json(obj)).hexdigest()


def record_sha256(record: dict) -> str:
    """Hash of a run file's content without its own ``sha256`` field."""
    return sha256_json({k: v for k, v in record.items() if k != "sha256"})


def n_frames(method: dict) -> int:
    """How many frames a result's method scored (``frames`` is a count or the list of frames)."""
    f = method["frames"]
    return f if isinstance(f, int) else len(f)


def slug(text: str) -> str:
    """A file-name-safe lower-case form of ``text`` (runs of other characters become '-')."""
    s = re.sub(r"[^a-z0-9.]+", "-", str(text).lower()).strip("-.")
    return s or "run"


# ---------------------------------------------------------------------------------------------
# reading JSON with errors that name the file
# ---------------------------------------------------------------------------------------------
def read_json(path: Path, what: str = "file") -> Any:
    """Parsed JSON of a regular file; every problem (not found, not a regular file, not UTF-8, bad
    syntax, NaN / Infinity / out-of-range numbers, nesting too deep) is a FormatError or
    UsageError naming the file (and the line where known)."""
    from mvbench.fileio import read_json as _read

    return _read(path, what, label="not valid JSON", finite=True)


def get_field(obj: Any, dotted: str, path: Path, kinds: tuple = (), optional: bool = False):
    """obj[a][b]... for ``dotted='a.b'``; FormatError naming the field when missing or mistyped."""
    cur = obj
    for part in dotted.split("."):
        if isinstance(cur, dict) and part in cur:
            cur = cur[part]
        elif isinstance(cur, list) and part.isdigit() and int(part) < len(cur):
            cur = cur[int(part)]
        else:
            if optional:
                return None
            raise FormatError(f"missing field '{dotted}'", path,
                              hint="write results with `mvbench eval --json OUT`")
    if kinds and (not isinstance(cur, kinds) or (isinstance(cur, bool) and bool not in kinds)):
        names = "/".join(k.__name__ for k in kinds)
        raise FormatError(f"field '{dotted}' should be {names}, found {type(cur).__name__} {cur!r:.40}", path)
    return cur


def _check_command(cmd: Any, dotted: str, path: Path) -> None:
    if isinstance(cmd, list) and not all(isinstance(t, str) for t in cmd):
        raise FormatError(f"field '{dotted}' should be a string or a list of strings", path)


def _finite(x, dotted: str, path: Path) -> float:
    if not math.isfinite(x):
        raise FormatError(f"field '{dotted}' is not a finite number ({x})", path)
    return float(x)


# ---------------------------------------------------------------------------------------------
# eval results
# ---------------------------------------------------------------------------------------------
def validate_result(result: Any, path: Path) -> None:
    """Check that ``result`` is a complete, self-consistent `mvbench eval --json` result.

    Required: mvbench_version, command, settings.{dataset, split, compat, radius, mask_mode},
    gt.sha256, and per method name, file, sha256, frames, metrics (percent), counts. Counts must
    add up (TP+FP = N_pred, TP+FN = N_gt) and MODA, precision, recall must follow from them.
    """
    num = (int, float)
    if not isinstance(result, dict):
        raise FormatError("an eval result must be a JSON object", path)
    get_field(result, "mvbench_version", path, (str,))
    _check_command(get_field(result, "command", path, (str, list)), "command", path)
    from mvbench.leaderboard.settings import check_settings
    from mvbench.leaderboard.text import one_line
    check_settings(get_field(result, "settings", path, (dict,)), path)
    for key in ("dataset", "split", "compat", "radius"):
        get_field(result, f"settings.{key}", path)
    get_field(result, "settings.split", path, (str,))
    compat = get_field(result, "settings.compat", path, (str,))
    if compat not in MODES:
        raise FormatError(f"settings.compat is {compat!r}; expected one of {', '.join(MODES)}", path)
    _finite(get_field(result, "settings.radius", path, num), "settings.radius", path)
    if "mask" not in result["settings"]:
        raise FormatError("missing field 'settings.mask' (null when no mask was used)", path)
    get_field(result, "gt", path, (dict,))
    get_field(result, "gt.sha256", path, (str,))
    methods = get_field(result, "methods", path, (list,))
    if not methods:
        raise FormatError("field 'methods' is empty: the result scores no method", path)
    names = set()
    for i, m in enumerate(methods):
        p = f"methods.{i}"
        name = get_field(result, f"{p}.name", path, (str,))
        if name in names:
            raise FormatError(f"method name {name!r} appears twice", path)
        names.add(name)
        one_line(get_field(result, f"{p}.file", path, (str,)), f"field '{p}.file'", path)
        one_line(name, f"field '{p}.name'", path)
        notes = get_field(result, f"{p}.notes", path, optional=True)
        if notes is not None and (not isinstance(notes, list) or not all(isinstance(n, str) for n in notes)):
            raise FormatError(f"field '{p}.notes' should be a list of strings", path)
        get_field(result, f"{p}.sha256", path, (str,))
        frames = get_field(result, f"{p}.frames", path, (int, list))
        if isinstance(frames, int) and frames <= 0:
            raise FormatError(f"field '{p}.frames' must be positive, found {frames}", path)
        met = {}
        for entry in metric_table("detection"):
            k = entry.name
            if not entry.required and k not in (m.get("metrics") or {}):
                continue                  # a metric added after this record was written
            v = get_field(result, f"{p}.metrics.{k}", path)
            if v is not None:
                if not isinstance(v, num) or isinstance(v, bool):
                    raise FormatError(f"field '{p}.metrics.{k}' should be a number, found {v!r:.40}", path)
                v = _finite(v, f"{p}.metrics.{k}", path)
            met[k] = v
        cnt = {k: get_field(result, f"{p}.counts.{k}", path, (int,)) for k in COUNTS}
        for k, v in cnt.items():
            if v < 0:
                raise FormatError(f"field '{p}.counts.{k}' is negative ({v})", path)
        if cnt["TP"] + cnt["FP"] != cnt["N_pred"] or cnt["TP"] + cnt["FN"] != cnt["N_gt"]:
            raise FormatError(f"method {name!r}: counts do not add up (TP+FP must equal N_pred and "
                              f"TP+FN must equal N_gt; found {cnt})", path)
        check_metrics(name, met, cnt, compat, path)
        if result["settings"].get("collection") is True:
            from mvbench.leaderboard.collection import validate_collection
            validate_collection(result, p, path)
        ci = get_field(result, f"{p}.ci", path, (dict,), optional=True)
        for k, v in (ci or {}).items():
            if k not in METRICS or v == [None, None]:
                continue
            if (not isinstance(v, list) or len(v) != 2 or not all(isinstance(x, num) for x in v)
                    or not all(math.isfinite(x) for x in v) or v[0] > v[1]):
                raise FormatError(f"field '{p}.ci.{k}' should be [low, high] with low <= high, found {v!r}", path)


# ---------------------------------------------------------------------------------------------
# run files
# ---------------------------------------------------------------------------------------------
@dataclass
class Run:
    """One verified run file: one method of one eval result, placed on one board."""

    path: Path
    record: dict
    method: dict = field(init=False)

    def __post_init__(self):
        want = self.record["method"]["result_name"]
        self.method = next(m for m in self.record["result"]["methods"] if m["name"] == want)

    @property
    def name(self) -> str:
        return self.record["name"]

    @property
    def board(self) -> str:
        return self.record["board"]

    @property
    def result(self) -> dict:
        return self.record["result"]

    @property
    def settings(self) -> dict:
        return self.record["result"]["settings"]


def load_run(path: Path) -> Run:
    """Read and verify one run file: schema, both hashes, and the result's consistency."""
    path = Path(path)
    rec = read_json(path)
    if not isinstance(rec, dict):
        raise FormatError("a run file must be a JSON object", path)
    fmt = rec.get("format")
    if fmt != RUN_FORMAT:
        raise FormatError(f"format is {fmt!r}, expected {RUN_FORMAT!r}", path,
                          hint="add eval results with `mvbench leaderboard add RESULT.json`")
    for key, kinds in (("name", (str,)), ("board", (str,)), ("method", (dict,)),
                       ("method.result_name", (str,)), ("method.name", (str,)), ("result", (dict,)),
                       ("result_sha256", (str,)), ("sha256", (str,))):
        get_field(rec, key, path, kinds)
    _check_wrapper(rec, path)
    if rec["name"] != path.stem:
        raise FormatError(f"run name {rec['name']!r} does not match the file name", path,
                          hint="rename the file back or re-add it")
    got = sha256_json(rec["result"])
    if got != rec["result_sha256"]:
        raise FormatError(f"hash mismatch: the result hashes to {got[:12]}… but result_sha256 records "
                          f"{rec['result_sha256'][:12]}…; the file was edited after it was added", path,
                          hint="re-create it with `mvbench leaderboard add RESULT.json --force`")
    got = record_sha256(rec)
    if got != rec["sha256"]:
        raise FormatError(f"hash mismatch: the run file hashes to {got[:12]}… but sha256 records "
                          f"{rec['sha256'][:12]}…; the file was edited after it was added", path,
                          hint="re-create it with `mvbench leaderboard add RESULT.json --force`")
    validate_result(rec["result"], path)
    if not any(m["name"] == rec["method"]["result_name"] for m in rec["result"]["methods"]):
        raise FormatError(f"method {rec['method']['result_name']!r} is not in the result", path)
    from mvbench.leaderboard.command import check_command, eval_command
    check_command(rec, eval_command(rec["result"]), path)
    return Run(path, rec)


def _check_wrapper(rec: dict, path: Path) -> None:
    """The run file's own fields (besides the result) have the types the board and renderer use."""
    check_free_text(rec, path)
    verified = get_field(rec, "verified", path, (dict,), optional=True) or {}
    masks = verified.get("mask_sha256") or []
    if not isinstance(masks, list) or not all(isinstance(h, str) for h in masks):
        raise FormatError("field 'verified.mask_sha256' should be a list of sha256 strings", path)
    frames = verified.get("frames")
    if frames is not None:
        for k in (("count", "outside_split") if isinstance(frames, dict) and "outside_split" in frames
                  else ("first", "last", "count")):             # a collection run: its sequences' frames
            get_field(rec, f"verified.frames.{k}", path, (int,))


def check_free_text(rec: dict, path: Path) -> None:
    """A run file's shown free text (label, citation, note, inputs): strings of one line
    (:func:`mvbench.leaderboard.text.one_line`); detection and tracking runs alike."""
    from mvbench.leaderboard.text import one_line
    for key in ("method.name", "method.citation", "method.note", "method.inputs"):
        v = get_field(rec, key, path, optional=True)
        if v is not None or key == "method.name":
            one_line(v, f"field '{key}'", path)


def load_runs(runs_dir: Path) -> list[Run]:
    """Every ``*.json`` under ``runs_dir`` (sorted by name), each verified; [] if the folder is absent."""
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        return []
    return [load_run(p) for p in sorted(runs_dir.glob("*.json"))]


def make_record(name: str, board: str, result: dict, method: dict, display_name: str,
                citation: str, note: str, source_name: str, source_sha256: str,
                verified: dict, inputs: str = "images") -> dict:
    """A complete run-file dict (hashes filled in) for ``method`` of ``result``.

    ``verified``: what ``add`` checked on disk ({"mask_sha256": [...], "files": {path: status}}).
    """
    rec = {
        "format": RUN_FORMAT,
        "name": name,
        "board": board,
        "method": {"result_name": method["name"], "name": display_name, "citation": citation, "note": note,
                   "inputs": inputs},
        "command": result["command"],
        "source": {"file": source_name, "sha256": source_sha256},
        "verified": verified,
        "result": result,
        "result_sha256": sha256_json(result),
    }
    rec["sha256"] = record_sha256(rec)
    return rec
