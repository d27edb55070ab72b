"""`mvbench leaderboard add RESULT.json`: verify an eval result (re-running it) and write its runs."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from mvbench.datasets.kinds import KINDS, grid_for
from mvbench.errors import FormatError, OutputExistsError, UsageError
from mvbench.leaderboard.collection import COLLECTION, collection_frames, is_collection
from mvbench.leaderboard.command import eval_command
from mvbench.leaderboard.boards import Board, BoardSet, board_mismatches, load_boards, mask_hashes, normalise_dataset
from mvbench.leaderboard.folder import DEFAULT_DIR, default_board_dir
from mvbench.leaderboard.provenance import portable_files, portable_result, refuse_machine_paths
from mvbench.leaderboard.records import (NAME_RE, RUN_FORMAT, Run, load_run, load_runs, make_record, read_json,
                                         sha256_json, slug, validate_result)
from mvbench.leaderboard.reeval import locate, need_file, verify_by_reevaluation
from mvbench.leaderboard.rows import IMAGES
from mvbench.leaderboard.text import one_line


def _verify_self_hash(result: dict, path: Path) -> None:
    """A result may carry ``"sha256"``: the canonical-JSON hash of itself without that field."""
    if "sha256" not in result:
        return
    got = sha256_json({k: v for k, v in result.items() if k != "sha256"})
    if got != result["sha256"]:
        raise FormatError(f"hash mismatch: the result hashes to {got[:12]}… but its sha256 field records "
                          f"{str(result['sha256'])[:12]}…; it was edited after `mvbench eval` wrote it", path,
                          hint="re-run `mvbench eval --json`")


def _verify_inputs(result: dict, bases: Sequence[Path], path: Path) -> dict[str, str]:
    """Re-hash the prediction and GT files; refuse any that changed or that are not here."""
    from mvbench.evaluation.collection import tree_sha256 as prediction_sha256

    items = [(m["file"], m["sha256"], f"method {m['name']!r}") for m in result["methods"]]
    gt = result.get("gt", {})
    if isinstance(gt.get("path"), str):
        items.append((gt["path"], gt["sha256"], "ground truth"))
    status: dict[str, str] = {}
    for f, sha, what in items:
        got = prediction_sha256(need_file(f, f"{what}'s file", bases, path))   # a folder of a collection too
        if got != sha:
            raise FormatError(f"{what}: {f} now hashes to {got[:12]}…, the result records {sha[:12]}…; "
                              "the file changed after it was scored", path, hint="re-run `mvbench eval --json`")
        status[f] = "sha256 re-checked"
    return status


def _prediction_frames(result: dict, m: dict, bases: Sequence[Path]) -> dict | None:
    """First/last/count of the frames in ``m``'s prediction file as eval read it (None: unreadable)."""
    from mvbench.errors import MvbenchError

    s = result["settings"]
    if is_collection(result):                       # its sequences' frames: {"count", "outside_split"}
        return collection_frames(result, m, bases)
    kind = normalise_dataset(s.get("dataset"))
    p = locate(m["file"], bases)
    if p is None or kind not in KINDS:              # a kind of the registry: its grid and split
        return None
    try:
        from mvbench.datasets import standard_split
        from mvbench.evaluation.files.readers import read_raw, to_metres
        from mvbench.evaluation.files.layouts import resolve_layout
        lay = resolve_layout(s.get("format") or "auto", p, axes=s.get("axes"), unit=s.get("unit"),
                             frames=s.get("frames"), origin=s.get("origin"))
        df = to_metres(read_raw(p, lay), lay, grid_for(kind), standard_split(kind, None, "test"))
    except MvbenchError:
        return None
    fr = sorted(set(int(f) for f in df["frame"].tolist()))
    return {"first": fr[0], "last": fr[-1], "count": len(fr)} if fr else None


def _pick_board(boards: BoardSet, board: str | None, result: dict, m: dict, found: set[str],
                frames: dict | None, path: Path) -> Board:
    if board is not None:
        b = boards.get(board)
        why = board_mismatches(b, boards, result, m, found, frames)
        if why:
            raise UsageError(f"method {m['name']!r} does not fit board {b.id!r}: " + "; ".join(why), path)
        return b
    fits = [b for b in boards.boards if not board_mismatches(b, boards, result, m, found, frames)]
    if len(fits) == 1:
        return fits[0]
    if len(fits) > 1:
        raise UsageError(f"method {m['name']!r} fits several boards ({', '.join(b.id for b in fits)})", path,
                         hint="choose one with --board")
    ds = COLLECTION if is_collection(result) else normalise_dataset(result["settings"].get("dataset"))
    near = [b for b in boards.boards if b.dataset == ds] or list(boards.boards)
    why = {b.id: board_mismatches(b, boards, result, m, found, frames) for b in near}
    best = min(near, key=lambda b: len(why[b.id]))
    raise UsageError(f"method {m['name']!r} fits no board; closest {best.id!r}: " + "; ".join(why[best.id]), path)


def _read_source(path: Path, method, label, citation, note, inputs) -> tuple[dict, str | None, str | None, str, str, str]:
    """The eval result in ``path`` (or in a run file from elsewhere, whose hashes must match)."""
    obj = read_json(path)
    if not (isinstance(obj, dict) and obj.get("format") == RUN_FORMAT):
        return obj, method, label, citation, note, inputs or IMAGES
    run = load_run(path)
    m = run.record["method"]
    return (run.result, method or m["result_name"], label or m["name"], citation or m.get("citation", ""),
            note or m.get("note", ""), inputs or m.get("inputs") or IMAGES)


def _chosen_methods(result: dict, method: str | None, name: str | None, label: str | None, path: Path) -> list[dict]:
    methods = result["methods"]
    if method is not None:
        methods = [m for m in methods if m["name"] == method]
        if not methods:
            raise UsageError(f"no method {method!r} in the result; it has: "
                             + ", ".join(m["name"] for m in result["methods"]), path)
    if name is not None and len(methods) > 1:
        raise UsageError("--name names one run, but the result has several methods", path,
                         hint="pick one with --method")
    if label is not None and len(methods) > 1:
        raise UsageError("--label names one method, but the result has several", path, hint="pick one with --method")
    return methods


def _refuse_duplicates(existing: list[Run], planned: list[tuple[Path, dict]], target: Path, b: Board,
                       result: dict, m: dict, force: bool, path: Path) -> None:
    s = result["settings"]
    for r in existing:
        if r.path.resolve() == target.resolve() and force:
            continue
        if (r.board == b.id and r.method["sha256"] == m["sha256"] and r.settings.get("compat") == s.get("compat")
                and r.settings.get("mask_mode") == s.get("mask_mode")):
            raise UsageError(f"duplicate: {r.path} already holds these predictions (sha256 "
                             f"{m['sha256'][:12]}…) on board {b.id!r} in mode {s['compat']!r}", path)
    if target.exists() and not force:
        raise OutputExistsError("a run of this name exists", target,
                                hint="pass --name to choose another or --force to replace it")
    for t, rec in planned:
        pm = next(x for x in result["methods"] if x["name"] == rec["method"]["result_name"])
        if rec["board"] == b.id and pm["sha256"] == m["sha256"]:
            raise UsageError(f"methods {pm['name']!r} and {m['name']!r} are the same predictions "
                             f"(sha256 {m['sha256'][:12]}…)", path, hint="add one of them with --method")
    if any(t == target for t, _ in planned):
        raise UsageError(f"two methods would both be written to {target}", path, hint="add them one by one with --name")


def add(result_path: str | Path, board_dir: str | Path = DEFAULT_DIR, board: str | None = None,
        method: str | None = None, name: str | None = None, label: str | None = None,
        citation: str = "", note: str = "", force: bool = False, inputs: str | None = None) -> list[Path]:
    """Validate an `mvbench eval --json` result and add its method(s) as runs/<name>.json.

    Refused (MvbenchError, one line): missing fields or inconsistent numbers, prediction/GT files
    that changed since scoring or are not here, numbers that a fresh evaluation with the recorded
    settings does not reproduce exactly (metrics, counts, CIs), settings that fit no board (or not
    ``board``), a duplicate of an existing run (same predictions, board, mode and mask mode), an
    existing run name without ``force``, and run files whose hashes do not match (hand-edited).
    ``inputs``: what the method was given (default ``images``; e.g. ``GT boxes + noise`` for a
    method fed the annotations: such runs are ranked in their own section). Paths under
    ``$MVBENCH_DATA`` are recorded as ``$MVBENCH_DATA/...``; a result naming paths that only this
    machine has (absolute ones elsewhere, ``..``) is refused (:mod:`mvbench.leaderboard.provenance`).
    """
    from mvbench.fileio import check_outputs, sha256_file, write_json

    path, d = Path(result_path), Path(board_dir)
    boards = load_boards(d)
    result, method, label, citation, note, inputs = _read_source(path, method, label, citation, note, inputs)
    if not isinstance(inputs, str) or not inputs.strip():
        raise UsageError("--inputs must name what the method was given (e.g. images, GT boxes + noise)", path)
    for flag, text in (("--label", label), ("--citation", citation), ("--note", note), ("--inputs", inputs)):
        if text is not None:
            one_line(text, flag, path)
    if isinstance(result, dict) and result.get("task") == "tracking":
        from mvbench.leaderboard.tracking import add_track
        return add_track(result, path, d, board=board, method=method, name=name, label=label,
                         citation=citation, note=note, force=force, inputs=inputs.strip())
    validate_result(result, path)
    _verify_self_hash(result, path)
    methods = _chosen_methods(result, method, name, label, path)
    base = d.absolute().parent                        # where `check` looks for relative paths
    portable = portable_result(result, base)
    refuse_machine_paths(portable, path, base)
    portable["command"] = eval_command(portable)      # shown: rebuilt from the settings, never as given
    bases = (path.parent,)
    files = _verify_inputs(result, bases, path)
    found = mask_hashes(result, path.parent)
    existing = load_runs(d / "runs")
    planned: list[tuple[Path, dict]] = []
    for m in methods:
        frames = _prediction_frames(result, m, bases)
        b = _pick_board(boards, board, result, m, found, frames, path)
        run_name = name or slug(f"{label or m['name']}-{b.id}-{result['settings']['compat']}")
        if not NAME_RE.match(run_name):
            raise UsageError(f"run name {run_name!r}: use lower-case letters, digits, '.', '_' and '-'", path)
        target = d / "runs" / f"{run_name}.json"
        _refuse_duplicates(existing, planned, target, b, result, m, force, path)
        rec = make_record(run_name, b.id, portable, m, label or m["name"], citation, note,
                          path.name, sha256_file(path),
                          {"mask_sha256": sorted(found), "files": portable_files(files, base), "frames": frames},
                          inputs.strip())
        planned.append((target, rec))
    verify_by_reevaluation(result, path, bases)     # last of the checks: the slowest
    # the run files replace runs of the same name (checked above), never the RESULT read
    check_outputs({f"run {t.name}": t for t, _ in planned}, {"RESULT": path}, force=True, parents=True)
    written = [write_json(t, rec, force=True, parents=True) for t, rec in planned]
    for t in written:
        load_run(t)  # what we wrote reads back and verifies
    return written


def leaderboard_add(result: str | Path, board: str | None = None, method: str | None = None,
                    name: str | None = None, label: str | None = None, citation: str = "", note: str = "",
                    board_dir: str | Path | None = None, no_render: bool = False,
                    force: bool = False, inputs: str | None = None) -> tuple[list[Path], list[Path]]:
    """`mvbench leaderboard add`: (run files added, rendered files written; none with ``no_render``)."""
    from mvbench.leaderboard.publish import render

    d = board_dir or default_board_dir()
    added = add(result, d, board=board, method=method, name=name, label=label, citation=citation,
                note=note, force=force, inputs=inputs)
    return added, ([] if no_render else render(d))
