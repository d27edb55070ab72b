"""The output folder of `mvbench demo`: refused unless new, empty or made by demo (``--force``),
written as a hidden sibling and swapped into place at the end.

A killed run leaves the old folder (or, for the instant between two renames, none) or the new one,
never new scores beside old ones. The cached synthetic set and trained model of the old folder
are carried into the new one as hard links (copies where the file system has none): their files
are only ever replaced by renames, so the old folder stays as it was until the swap.
"""
from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

from mvbench.errors import UsageError
from mvbench.synth.output import abort, check_replaceable, swap, work_folder  # noqa: F401 (abort re-exported)

#: the file that says demo made the folder (what --force may replace)
MARKER = "mvbench_demo.json"
#: what demo writes at the top of its folder; the caches are carried over to the next run
CACHES = ("data", "mvchm-demo-run")
ENTRIES = (MARKER, *CACHES, "predictions", "tracks", "eval.json", "eval_tracks.json")
_PICTURE = re.compile(r"(bev|overlay)_frame-?\d+\.png")
TAG = "demo"


def _ours(name: str) -> bool:
    return name in ENTRIES or bool(_PICTURE.fullmatch(name))


def plan(out, force: bool) -> tuple[Path, bool]:
    """(the folder, links resolved; whether it exists non-empty), checked before anything is done."""
    p = Path(out)
    if p.is_symlink():
        if not p.exists():
            raise UsageError("is a dangling symbolic link", p)
        p = Path(os.path.realpath(p))
    return p, check_replaceable(p, out, MARKER, force, "mvbench demo", _ours)


def start(final: Path, exists: bool) -> Path:
    """The work folder beside ``final``, holding the old folder's caches (hard links)."""
    work = work_folder(final, TAG)
    for name in CACHES if exists else ():
        src = final / name
        if src.is_dir() and not src.is_symlink():
            shutil.copytree(src, work / name, symlinks=True, copy_function=_link_or_copy)
    return work


def _link_or_copy(src, dst) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def relocate(obj, work: Path, final_name: str):
    """``obj`` (a JSON value) with every path under the work folder named as under the final one."""
    w = str(work)
    if isinstance(obj, str):
        return obj.replace(w, final_name)
    if isinstance(obj, list):
        return [relocate(v, work, final_name) for v in obj]
    if isinstance(obj, dict):
        return {k: relocate(v, work, final_name) for k, v in obj.items()}
    return obj


def commit(work: Path, final: Path, exists: bool, args: dict) -> None:
    """Write the marker and swap the finished work folder into place."""
    from mvbench._version import __version__
    from mvbench.fileio import write_json
    write_json(work / MARKER, {"mvbench_demo": 1, "mvbench_version": __version__, "args": args})
    swap(work, final, exists, TAG)


