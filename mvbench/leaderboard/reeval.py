"""Re-run the evaluation an `mvbench eval --json` result records and compare every number.

A result names its prediction files (with their sha256), its ground truth and every setting
(mode, radius, mask, bootstrap resamples and seed), so the numbers it claims can be recomputed.
``add`` and ``check`` do so: a result whose metrics, counts or confidence intervals differ from a
fresh evaluation in any digit is refused, naming the field.
"""
from __future__ import annotations

import math
import shlex
from pathlib import Path
from typing import Any, Sequence

from mvbench.errors import FormatError, MvbenchError, UsageError
from mvbench.leaderboard.records import COUNTS, METRICS

SPLITS = ("train", "test", "all")
#: per-method fields that must equal a fresh evaluation (counts first: the others follow from them)
METHOD_FIELDS = ("sha256", "frames", "counts", "metrics", "ci", "sweep")   # reported in this order
GT_FIELDS = ("sha256", "n_points")
#: floats (metrics, CI bounds) must agree to this relative tolerance: summation order may differ
#: in the last binary digit between numpy builds; any edit a reader could see is far larger
FLOAT_REL_TOL = 1e-9
_ORDER = {k: i for i, k in enumerate(COUNTS + METRICS)}      # differences named in this order


def locate(recorded: str, bases: Sequence[Path]) -> Path | None:
    """The file or folder a result names: ``$MVBENCH_DATA/...`` expanded from the environment
    (UsageError when unset); other paths as written (relative to the working folder), else
    relative to each of ``bases`` in turn; None when none exists."""
    from mvbench.datasets.datapaths import expand_data_path, names_data_dir

    p = Path(expand_data_path(recorded))
    if names_data_dir(recorded):
        return p if p.exists() else None
    for cand in [p] + ([] if p.is_absolute() else [Path(b) / p for b in bases]):
        if cand.exists():
            return cand
    return None


def need_file(recorded: Any, what: str, bases: Sequence[Path], path: Path) -> str:
    found = locate(str(recorded), bases)
    if found is None:
        from mvbench.datasets.datapaths import DATA_ENV, data_dir, names_data_dir
        if names_data_dir(str(recorded)):
            raise UsageError(f"cannot re-evaluate: {what} {recorded} is not found here "
                             f"({DATA_ENV}={data_dir()})", path, hint=f"set {DATA_ENV} to the folder holding the datasets and the released "
                                        "prediction files (docs/leaderboard.md lists where each comes from)")
        raise UsageError(f"cannot re-evaluate: {what} {recorded} is not found here", path,
                         hint="run from the folder where `mvbench eval` was run (the repository root "
                              "for leaderboard/runs), with the data in place")
    return str(found)


def _split_arg(result: dict) -> str | None:
    """The --split the evaluation was given: from its command line, else a strict-mode split name."""
    cmd = result.get("command")
    try:
        tokens = shlex.split(cmd) if isinstance(cmd, str) else [str(t) for t in cmd or []]
    except ValueError:
        tokens = []
    for i, t in enumerate(tokens):
        if t == "--split" and i + 1 < len(tokens):
            return tokens[i + 1]
        if t.startswith("--split="):
            return t.split("=", 1)[1]
    s = result["settings"]
    return s.get("split") if s.get("compat") == "strict" and s.get("split") in SPLITS else None


def _pred_args(result: dict, bases: Sequence[Path], path: Path) -> list[str]:
    """NAME=PATH[@FORMAT] for every method of the result, so the fresh one names them alike."""
    from mvbench.evaluation.formats import ALIASES, PRESETS

    fmt = result["settings"].get("format") or "auto"
    out = []
    for m in result["methods"]:
        arg = f"{m['name']}={need_file(m['file'], 'prediction file', bases, path)}"
        own = str(m.get("format") or "").lower()
        if own and own != fmt and (own in PRESETS or own in ALIASES):
            arg += f"@{own}"
        out.append(arg)
    return out


def eval_options(result: dict, bases: Sequence[Path], path: Path) -> dict:
    """Keyword options of :func:`mvbench.evaluation.run.evaluate_files` that reproduce ``result``."""
    s, gt = result["settings"], result.get("gt") or {}
    opts: dict[str, Any] = {"dataset": s.get("dataset"), "split": _split_arg(result),
                            "format": s.get("format") or "auto", "compat": s["compat"],
                            "radius": s["radius"], "mask_grid": s.get("mask_grid"),
                            "mask_mode": s.get("mask_mode") or "both",
                            "command": result["command"]}
    for key in ("axes", "unit", "frames", "gt_format"):
        if s.get(key) is not None:
            opts[key] = s[key]
    for key, default in (("ci", 95.0), ("bootstrap", 1000), ("seed", 0), ("block", 1)):
        opts[key] = s.get(key, default)
    opts["origin"] = tuple(s["origin"]) if s.get("origin") else None
    opts["sweep"] = list(s["sweep"]) if s.get("sweep") else None
    opts["allow_extra_frames"] = bool(s.get("allow_extra_frames", False))
    opts["no_check"] = not bool(s.get("check", True))
    for key in ("score_column", "threshold", "nuscenes_unit"):    # a scored run (docs/scored.md)
        if s.get(key) is not None:
            opts[key] = s[key]
    if s.get("threshold_from"):
        opts["threshold_from"] = [(f"{n}=" if n else "") + str(need_file(p, "validation prediction file", bases, path))
                                  for n, p in s["threshold_from"].items()]
        vf = s.get("val_frames")
        opts["val_frames"] = vf if isinstance(vf, list) else None
    root = s.get("root") or (gt.get("root") if "path" not in gt else None)
    if root:
        opts["root"] = need_file(root, "dataset folder", bases, path)
    if isinstance(gt.get("path"), str):
        opts["gt"] = need_file(gt["path"], "ground-truth file", bases, path)
    if isinstance(s.get("mask"), str) and s["mask"]:
        opts["mask"] = need_file(s["mask"], "mask file", bases, path)
    return opts


def reevaluate(result: dict, path: Path, bases: Sequence[Path] = ()) -> dict:
    """The JSON document a fresh `mvbench eval` with the recorded settings writes."""
    from mvbench.evaluation.run import evaluate_files

    opts = eval_options(result, bases, path)
    preds = _pred_args(result, bases, path)
    try:
        return evaluate_files(preds, **opts).document()
    except MvbenchError as e:
        raise FormatError(f"re-evaluation with the recorded settings fails: {e}", path) from None


def _differences(recorded: Any, fresh: Any, dotted: str) -> list[tuple[str, Any, Any]]:
    """(field, recorded, fresh) for every leaf that differs: integers and strings exactly, floats to
    :data:`FLOAT_REL_TOL` (an edit shows; a last-digit difference of another numpy build does not)."""
    if isinstance(recorded, dict) and isinstance(fresh, dict):
        out = []
        for k in sorted(set(recorded) | set(fresh), key=lambda k: (_ORDER.get(k, len(_ORDER)), str(k))):
            out += _differences(recorded.get(k), fresh.get(k), f"{dotted}.{k}" if dotted else str(k))
        return out
    if isinstance(recorded, list) and isinstance(fresh, list) and len(recorded) == len(fresh):
        out = []
        for i, (a, b) in enumerate(zip(recorded, fresh)):
            out += _differences(a, b, f"{dotted}.{i}")
        return out
    if isinstance(recorded, bool) or isinstance(fresh, bool):
        same = recorded is fresh
    elif isinstance(recorded, float) or isinstance(fresh, float):
        same = (isinstance(recorded, (int, float)) and isinstance(fresh, (int, float))
                and math.isclose(recorded, fresh, rel_tol=FLOAT_REL_TOL, abs_tol=FLOAT_REL_TOL))
    else:
        same = recorded == fresh
    return [] if same else [(dotted, recorded, fresh)]


def compare(result: dict, fresh: dict, path: Path) -> None:
    """FormatError naming the first field of ``result`` that a fresh evaluation does not give."""
    diffs = [d for k in GT_FIELDS for d in _differences((result.get("gt") or {}).get(k),
                                                        (fresh.get("gt") or {}).get(k), f"gt.{k}")]
    names = [m["name"] for m in result["methods"]]
    got = {m["name"]: m for m in fresh["methods"]}
    if sorted(got) != sorted(names):
        raise FormatError(f"re-evaluation scores methods {sorted(got)}, the result lists {sorted(names)}", path)
    for i, m in enumerate(result["methods"]):
        for k in METHOD_FIELDS:
            for field, a, b in _differences(m.get(k), got[m["name"]].get(k), k):
                diffs.append((f"method {m['name']!r}: {field}", a, b))
    if diffs:
        field, a, b = diffs[0]
        more = f" (and {len(diffs) - 1} more field(s))" if len(diffs) > 1 else ""
        raise FormatError(f"{field} is {_show(a)} but re-evaluation gives {_show(b)}{more}; the result "
                          "does not match its own prediction file", path, hint="re-run `mvbench eval --json`")


def _show(v: Any) -> str:
    return "null" if v is None else repr(v)


def verify_by_reevaluation(result: dict, path: Path, bases: Sequence[Path] = ()) -> None:
    """Re-run the recorded evaluation and require every metric, count and CI to match exactly."""
    compare(result, reevaluate(result, path, bases), path)
