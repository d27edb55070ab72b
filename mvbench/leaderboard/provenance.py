"""What a run records about where its files are: paths as a user has them, never this machine's.

``leaderboard add`` stores the eval result with every path under ``$MVBENCH_DATA`` written as
``$MVBENCH_DATA/...`` (command line, dataset root, mask, GT file, prediction files); ``add`` and
``check`` expand them from the environment when they re-read the files
(:func:`mvbench.datasets.datapaths.expand_data_path`). The numbers and hashes are untouched, so the
re-evaluation compares exactly as before.

A run must name its files as anyone who has the data has them. ``add`` also writes absolute
paths inside the folder that holds the leaderboard folder (the repository root) relative to it,
which is where ``check`` looks for them; :func:`machine_paths` lists what is left that only the
machine that added it has (absolute paths elsewhere, and relative ones that climb out with
``..``): ``add`` refuses such a run and ``check`` reports one.
"""
from __future__ import annotations

import copy
import os
import shlex
from pathlib import PurePosixPath, PureWindowsPath

from mvbench.datasets.datapaths import names_data_dir, portable_command, portable_path

#: (section, key) of the path-valued fields of an eval result besides its methods' files (and a
#: collection's ``gt.split_files``, a list)
PATH_FIELDS = (("settings", "root"), ("settings", "mask"), ("gt", "root"), ("gt", "path"), ("gt", "collection"))


def portable_result(result: dict, base=None) -> dict:
    """A copy of an eval result whose recorded paths name ``$MVBENCH_DATA`` instead of its value,
    and (with ``base``, the folder holding the leaderboard folder, from which ``check`` re-reads
    files) absolute paths under ``base`` relative to it."""
    out = copy.deepcopy(result)
    if "command" in out:
        out["command"] = portable_command(out["command"], base)
    moved: dict[str, str] = {}

    def move(p: str) -> str:
        moved[p] = portable_path(p, base)
        return moved[p]
    for section, key in PATH_FIELDS:
        d = out.get(section)
        if isinstance(d, dict) and isinstance(d.get(key), str):
            d[key] = move(d[key])
    for m in out.get("methods") or []:
        if isinstance(m, dict) and isinstance(m.get("file"), str):
            m["file"] = move(m["file"])
    gt = out.get("gt")
    if isinstance(gt, dict) and isinstance(gt.get("split_files"), list):
        gt["split_files"] = [move(f) if isinstance(f, str) else f for f in gt["split_files"]]
    _portable_notes(out, {k: v for k, v in moved.items() if k != v})
    return out


def _portable_notes(result: dict, moved: dict[str, str]) -> None:
    """The evaluator's notes name the files as they were given: written as the moved paths too
    (what the re-evaluation's notes read once their located paths are swapped back)."""
    for m in result.get("methods") or []:
        if isinstance(m, dict) and isinstance(m.get("notes"), list) and moved:
            notes = []
            for n in m["notes"]:
                for here, there in sorted(moved.items(), key=lambda kv: -len(kv[0])):
                    n = n.replace(here, there) if isinstance(n, str) else n
                notes.append(n)
            m["notes"] = notes


def portable_files(status: dict[str, str], base=None) -> dict[str, str]:
    """``verified.files`` ({recorded path: what was checked}) with portable keys."""
    return {portable_path(k, base): v for k, v in status.items()}


def _is_machine_path(word: str) -> bool:
    if not word or names_data_dir(word):
        return False
    if PurePosixPath(word).is_absolute() or PureWindowsPath(word).drive:
        return True
    return ".." in PurePosixPath(word.replace("\\", "/")).parts


def _command_paths(command) -> list[str]:
    try:
        words = shlex.split(command) if isinstance(command, str) else [str(w) for w in command or []]
    except ValueError:
        words = str(command).split()
    out = []
    for w in words:
        for part in (w, w.partition("=")[2]):           # --flag=PATH and NAME=PATH as well
            if ("/" in part or "\\" in part) and _is_machine_path(part):
                out.append(part)
                break
    return out


def _recorded_files(result: dict) -> list[str]:
    """Every path-valued field of a result (not the command line), in order."""
    out = []
    for section, key in PATH_FIELDS:
        d = result.get(section)
        if isinstance(d, dict) and isinstance(d.get(key), str):
            out.append(d[key])
    split_files = (result.get("gt") or {}).get("split_files")
    if isinstance(split_files, list):
        out += [f for f in split_files if isinstance(f, str)]
    tf = (result.get("settings") or {}).get("threshold_from")
    if isinstance(tf, dict):
        out += [v for v in tf.values() if isinstance(v, str)]
    out += [m["file"] for m in result.get("methods") or [] if isinstance(m, dict) and isinstance(m.get("file"), str)]
    return out


def _link_target_outside(word: str, base) -> str | None:
    """Where a recorded path, as found here, resolves through symbolic links when that is outside
    both the repository ``base`` and ``$MVBENCH_DATA`` (None otherwise): a link in the repository
    to a file elsewhere names a file only this machine has, as an absolute path would."""
    from mvbench.datasets.datapaths import data_dir, expand_data_path
    p = expand_data_path(word) if names_data_dir(word) and data_dir() is not None else word
    if names_data_dir(p):
        return None
    # where add / check find it: as written (relative: from the working folder), else in the repository
    for cand, where in [(p, os.getcwd())] + ([(os.path.join(base, p), base)] if not os.path.isabs(p) else []):
        if os.path.lexists(cand):
            real = os.path.realpath(cand)
            roots = [os.path.realpath(r) for r in {where, base, data_dir()} if r is not None]
            inside = any(real == r or real.startswith(r.rstrip(os.sep) + os.sep) for r in roots)
            return None if inside else real
    return None


def machine_paths(result: dict, base=None) -> list[str]:
    """The paths a (portable) result names that only one machine has, in order, without repeats;
    with ``base`` (the repository root) also those that lead out of it through a symbolic link."""
    found = _command_paths(result.get("command"))
    files = _recorded_files(result)
    found += [f for f in files if _is_machine_path(f)]
    if base is not None:
        for f in files:
            real = None if _is_machine_path(f) else _link_target_outside(f, base)
            if real:
                found.append(f"{f} (a link to {real})")
    return list(dict.fromkeys(found))


def refuse_machine_paths(result: dict, path, base=None) -> None:
    """UsageError when a result to be published names paths of this machine only."""
    from mvbench.errors import UsageError
    bad = machine_paths(result, base)
    if bad:
        shown = ", ".join(bad[:3]) + (f" (+{len(bad) - 3} more)" if len(bad) > 3 else "")
        raise UsageError(f"the result names paths that only this machine has: {shown}", path,
                         hint="keep the data and released predictions under $MVBENCH_DATA (set it before "
                              "`mvbench eval`) and your own prediction files inside the repository (e.g. "
                              "leaderboard/predictions/), run `mvbench eval` from the repository root, and add it again")
