"""The output folder of `mvbench synth`: a set appears whole or not at all.

Everything is written into a hidden work folder beside OUT (``.OUT.mvbench-synth-<pid>.tmp``,
holding the ``.mvbench_synth.partial`` marker that loaders refuse) and renamed into place at the
end, so a killed run leaves OUT absent or as it was. ``--force`` replaces only a folder that synth
made (it holds ``mvbench_synth.json``) and nothing else: the old folder is renamed aside, the new
one into place, then the old one removed. A non-empty folder without the marker, a set beside
files of the user's, ``/``, the home folder and the current folder or any folder above it are
refused even with ``--force``. A later run removes the work folders of runs that are no longer alive.
A GMVD-like collection (``--layout gmvd``) is one such set: its marker says ``"layout": "gmvd"``
and its own top-level entries (``COLLECTION_OUTPUTS``) are the ones it may hold.
"""
from __future__ import annotations

import json
import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

from mvbench.datasets.layout import PARTIAL_MARKER as PARTIAL, SYNTH_MARKER as MARKER
from mvbench.errors import MvbenchError, OutputExistsError, UsageError
from mvbench.fileio import read_text

#: what synth writes at the top of OUT (removed by --force before a rewrite of a synthetic set)
OUTPUTS = ("Image_subsets", "annotations_positions", "annotations_positions_outside", "calibrations",
           "truth", MARKER)
#: what `mvbench synth --layout gmvd` writes at the top of OUT (a collection: mvbench.synth.collection)
COLLECTION_OUTPUTS = ("DATASETS", "train_datapath.csv", "test_datapath.csv", MARKER)


@dataclass(frozen=True)
class Target:
    """Where a set goes: ``path`` (links resolved) and whether it exists and is non-empty."""

    path: Path
    exists: bool


def refuse_protected(p: Path, out) -> None:
    """Refuse ``/``, the home folder and the current folder or one above it as a folder to replace."""
    real = os.path.realpath(p)
    cwd = os.path.realpath(os.getcwd())
    if real == os.path.realpath(os.sep) or real == os.path.realpath(os.path.expanduser("~")):
        raise UsageError("is the filesystem root or the home folder; refusing to write a folder there", out,
                         hint="name a new folder inside it")
    if cwd == real or cwd.startswith(real.rstrip(os.sep) + os.sep):
        raise UsageError("is the current folder or one above it; refusing to replace it", out,
                         hint="name a new folder inside it")


def check_replaceable(p: Path, out, marker: str, force: bool, made_by: str, ours) -> bool:
    """Whether folder ``p`` (links resolved) exists non-empty and may be replaced: absent or empty
    -> False; else only with ``force``, only when it holds ``marker`` (``made_by`` wrote it) and
    every entry is one that command writes (``ours(name)``); OutputExistsError otherwise."""
    refuse_protected(p, out)
    if p.exists() and not p.is_dir():
        raise OutputExistsError("exists and is not a folder", out)
    if not p.exists() or not any(p.iterdir()):
        return False
    if not force:
        raise OutputExistsError("folder is not empty; refusing to write into it", out,
                                hint=f"pass --force to replace a folder that {made_by} made, or choose an empty folder")
    if not (p / marker).is_file():
        raise OutputExistsError(f"folder is not empty and has no {marker}: {made_by} did not make it; not touching "
                                "it even with --force", out, hint="choose another folder")
    others = sorted(q.name for q in p.iterdir() if not ours(q.name))
    if others:
        raise OutputExistsError(f"holds {len(others)} entr{'y' if len(others) == 1 else 'ies'} that {made_by} did not "
                                f"write ({', '.join(others[:3])}{', ...' if len(others) > 3 else ''}); --force "
                                "replaces the whole folder", out, hint="move them out first")
    return True


def _written_names(p: Path) -> tuple[str, ...]:
    """The top-level entries the synthetic set in ``p`` may hold: a collection's when its marker
    says ``"layout": "gmvd"``, else a dataset folder's."""
    try:
        layout = json.loads(read_text(p / MARKER, "synth marker")).get("layout")
    except (MvbenchError, ValueError, AttributeError):
        layout = None
    return (COLLECTION_OUTPUTS if layout == "gmvd" else OUTPUTS) + (PARTIAL,)


def plan_target(out, force: bool) -> Target:
    """Check OUT before anything is computed or written; raises OutputExistsError / UsageError."""
    p = Path(out)
    if p.is_symlink():
        if not p.exists():
            raise UsageError("is a dangling symbolic link", p)
        p = Path(os.path.realpath(p))
    return Target(p, check_replaceable(p, out, MARKER, force, "mvbench synth", lambda n: n in _written_names(p)))


def _sibling(target: Path, what: str, pid: int | None = None, tag: str = "synth") -> Path:
    return target.parent / f".{target.name}.mvbench-{tag}-{os.getpid() if pid is None else pid}.{what}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale(target: Path, tag: str = "synth") -> None:
    """Remove the work folders of earlier runs on ``target`` whose process is gone."""
    pat = re.compile(rf"\.{re.escape(target.name)}\.mvbench-{tag}-(\d+)\.(tmp|old)")
    for q in target.parent.iterdir():
        m = pat.fullmatch(q.name)
        if m and q.is_dir() and not q.is_symlink() and int(m.group(1)) != os.getpid() and not _alive(int(m.group(1))):
            shutil.rmtree(q, ignore_errors=True)


def work_folder(t: Path, tag: str = "synth") -> Path:
    """A new, empty hidden work folder beside ``t`` (whose parents are created), stale ones removed."""
    t.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(t, tag)
    work = _sibling(t, "tmp", tag=tag)
    if work.exists():
        shutil.rmtree(work)
    work.mkdir()
    return work


def swap(work: Path, t: Path, exists: bool, tag: str = "synth") -> None:
    """Put the finished ``work`` folder at ``t``: the old folder (``exists``) is renamed aside first,
    so ``t`` is the old folder, absent for an instant, or the new one; never a mix."""
    old = _sibling(t, "old", tag=tag)
    if exists:
        _move(t, old)
    elif t.is_dir():
        t.rmdir()                # an empty folder
    _move(work, t)
    shutil.rmtree(old, ignore_errors=True)


def start(target: Target) -> Path:
    """Create the work folder (with the partial marker) beside the target and return it."""
    work = work_folder(target.path)
    (work / PARTIAL).write_bytes(b"mvbench synth is writing this folder\n")
    return work


def _move(src: Path, dst: Path) -> None:
    os.rename(src, dst)


def commit(work: Path, target: Target) -> None:
    """Put the finished work folder in place (see the module docstring)."""
    (work / PARTIAL).unlink()
    swap(work, target.path, target.exists)


def abort(work: Path) -> None:
    """Remove the work folder of a run that failed."""
    shutil.rmtree(work, ignore_errors=True)


def write_whole(target: Target, out, fill) -> None:
    """``fill(work)`` writes the set into a new work folder, which then replaces the target; on any
    failure the work folder is removed and OUT is as it was (an OSError becomes one UsageError)."""
    try:
        work = start(target)
    except OSError as e:
        raise UsageError(f"cannot create the set's folder: {e.strerror or e}", e.filename or out) from None
    try:
        fill(work)
        commit(work, target)
    except OSError as e:            # a full disk, a folder made read-only meanwhile...
        abort(work)
        raise UsageError(f"cannot write the set: {e.strerror or e}", e.filename or out,
                         hint=f"{out} is as it was") from None
    except BaseException:
        abort(work)
        raise
