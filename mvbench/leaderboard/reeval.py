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
from typing import TYPE_CHECKING, Any, Sequence

from mvbench.errors import FormatError, MvbenchError, UsageError
from mvbench.leaderboard.records import COUNTS, METRICS

if TYPE_CHECKING:
    from mvbench.evaluation.options import EvalOptions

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
    scored_split = s.get("compat") == "strict" or s.get("collection") is True    # a collection's split, any mode
    return s.get("split") if scored_split and s.get("split") in SPLITS else None


def _format_suffix(m: dict, fmt: str) -> str:
    """``@FORMAT`` when a method was read with its own layout (not the result's ``--format``)."""
    from mvbench.evaluation.files.layouts import ALIASES, PRESETS

    own = str(m.get("format") or "").lower()
    return f"@{own}" if own and own != fmt and (own in PRESETS or own in ALIASES) else ""


def recorded_options(result: dict) -> tuple[list[str], EvalOptions]:
    """(PRED arguments, :class:`~mvbench.evaluation.options.EvalOptions`) that a result's methods
    and settings record (:meth:`~mvbench.evaluation.options.EvalOptions.from_settings`), paths as
    recorded: what its re-evaluation runs (paths located) and what its command line shows
    (:func:`mvbench.leaderboard.command.eval_command`). The split is the one the command gave
    (the settings record the split scored), the test split left out."""
    from dataclasses import replace
    from pathlib import PurePosixPath

    from mvbench.evaluation.options import EvalOptions

    s = result["settings"]
    fmt = s.get("format") or "auto"
    preds = []
    for m in result["methods"]:
        stem = PurePosixPath(m["file"].replace("\\", "/")).stem
        preds.append((m["file"] if m["name"] == stem else f"{m['name']}={m['file']}") + _format_suffix(m, fmt))
    split = _split_arg(result)
    opts = EvalOptions.from_settings(s, result.get("gt") or {})
    return preds, replace(opts, split=None if split == "test" else split)


def eval_options(result: dict, bases: Sequence[Path], path: Path, found: dict[str, str] | None = None) -> EvalOptions:
    """The :class:`~mvbench.evaluation.options.EvalOptions` that re-run ``result`` here: the
    recorded options (:func:`recorded_options`) with every file located (``$MVBENCH_DATA``
    expanded, relative paths found from ``bases``); ``found`` collects {located: recorded}."""
    from dataclasses import replace

    _, opts = recorded_options(result)
    here = {}
    if opts.threshold_from:
        here["threshold_from"] = tuple((f"{n}=" if n else "") + _here(p, "validation prediction file", bases, path, found)
                                       for n, p in result["settings"]["threshold_from"].items())
    for key, what in (("root", "dataset folder"), ("gt", "ground-truth file"), ("mask", "mask file")):
        if getattr(opts, key) is not None:
            here[key] = _here(getattr(opts, key), what, bases, path, found)
    return replace(opts, **here)


def _here(recorded: str, what: str, bases: Sequence[Path], path: Path, found: dict[str, str] | None) -> str:
    p = need_file(recorded, what, bases, path)
    if found is not None:
        found[p] = recorded
    return p


def _pred_args(result: dict, bases: Sequence[Path], path: Path, found: dict[str, str] | None = None) -> list[str]:
    """NAME=PATH[@FORMAT] for every method of the result, located here, so the fresh one names them alike."""
    fmt = result["settings"].get("format") or "auto"
    return [f"{m['name']}={_here(m['file'], 'prediction file', bases, path, found)}" + _format_suffix(m, fmt)
            for m in result["methods"]]


def reevaluate(result: dict, path: Path, bases: Sequence[Path] = ()) -> dict:
    """The JSON document a fresh `mvbench eval` with the recorded settings writes."""
    from mvbench.evaluation.run import evaluate_files

    found: dict[str, str] = {}
    opts = eval_options(result, bases, path, found)
    preds = _pred_args(result, bases, path, found)
    try:
        doc = evaluate_files(preds, opts, command=result["command"]).document()
    except MvbenchError as e:
        raise FormatError(f"re-evaluation with the recorded settings fails: {e}", path) from None
    return recorded_paths(doc, found)


def recorded_paths(doc: dict, found: dict[str, str]) -> dict:
    """``doc`` with every located path (in the evaluator's notes too) written as the result records it."""
    def swap(text: str) -> str:
        for here, recorded in sorted(found.items(), key=lambda kv: -len(kv[0])):
            text = text.replace(here, recorded)
        return text
    for m in doc.get("methods") or []:
        m["notes"] = [swap(n) for n in m.get("notes") or []]
    return doc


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


#: fields a fresh evaluation is not compared on: the command (rebuilt from the settings and
#: compared by :mod:`mvbench.leaderboard.command`), the result's own hash, and paths (where the
#: files are, recorded as ``$MVBENCH_DATA/...``; their content is compared by sha256)
NOT_COMPARED = {"": ("command", "sha256"), "settings": ("root", "mask", "threshold_from"),
                "gt": ("root", "path", "collection", "split_files"), "method": ("file",)}


def compare(result: dict, fresh: dict, path: Path, not_compared: dict = NOT_COMPARED) -> None:
    """FormatError naming the first field of ``result`` that a fresh evaluation does not give: the
    whole document (version, settings, GT, every method field, comparisons) but for
    ``not_compared`` (:data:`NOT_COMPARED`); GT hash and count first, then per method its counts,
    metrics and CIs."""
    def _without(d: Any, section: str) -> Any:
        return {k: v for k, v in d.items() if k not in not_compared[section]} if isinstance(d, dict) else d

    rg, fg = _without(result.get("gt") or {}, "gt"), _without(fresh.get("gt") or {}, "gt")
    diffs = [d for k in GT_FIELDS for d in _differences(rg.get(k), fg.get(k), f"gt.{k}")]
    names = [m["name"] for m in result["methods"]]
    got = {m["name"]: m for m in fresh["methods"]}
    if sorted(got) != sorted(names):
        raise FormatError(f"re-evaluation scores methods {sorted(got)}, the result lists {sorted(names)}", path)
    for m in result["methods"]:
        mine, theirs = _without(m, "method"), _without(got[m["name"]], "method")
        keys = list(METHOD_FIELDS) + sorted((set(mine) | set(theirs)) - set(METHOD_FIELDS))
        for k in keys:
            for field, a, b in _differences(mine.get(k), theirs.get(k), k):
                diffs.append((f"method {m['name']!r}: {field}", a, b))
    diffs += _differences({k: v for k, v in rg.items() if k not in GT_FIELDS},
                          {k: v for k, v in fg.items() if k not in GT_FIELDS}, "gt")
    diffs += _differences(_without(result.get("settings"), "settings"), _without(fresh.get("settings"), "settings"),
                          "settings")
    top = lambda d: {k: v for k, v in _without(d, "").items() if k not in ("methods", "gt", "settings")}  # noqa: E731
    diffs += _differences(top(result), top(fresh), "")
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
