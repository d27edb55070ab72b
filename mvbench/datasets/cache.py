"""mvbench's cache of what it derives from input files, keyed by their content.

Parsing a dataset's annotation files is most of what loading it costs (a 53-sequence collection:
6 000 JSON files, seconds); the arrays parsed from them are kept here under a key that is the
sha256 of the files' bytes (and of whatever else the result depends on), so a second command on
the same files reads the arrays instead, and a changed file is a different key. An entry is
only ever a speed-up: a missing, unreadable, damaged or foreign entry is a miss, a cache that
cannot be written is skipped, and nothing outside the cache folder is touched.

Where: ``$MVBENCH_CACHE`` (a folder; ``off`` or ``0`` turns the cache off), else
``$XDG_CACHE_HOME/mvbench``, else ``~/.cache/mvbench``. Each kind of entry has its own
subfolder (``annotations-1/``: the format's version is in the name); the cache keeps at most
:data:`LIMIT_BYTES` per kind, dropping the least recently used entries. ``leaderboard check``
does not use it (:func:`disabled`).
"""
from __future__ import annotations

import io
import os
import re
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

ENV = "MVBENCH_CACHE"
LIMIT_BYTES = 2 * 1024 ** 3
_OFF = {"", "0", "off", "no", "false", "none"}
_ENTRY = re.compile(r"[0-9a-f]{64}\.npz")


def directory() -> Path | None:
    """The cache folder, or None when ``$MVBENCH_CACHE`` turns it off."""
    value = os.environ.get(ENV)
    if value is not None:
        return None if value.strip().lower() in _OFF else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mvbench"


@contextmanager
def disabled():
    """Inside: no entry is read or written (``leaderboard check`` parses every file itself, so
    what it verifies never rests on a file outside the repository and the data)."""
    before = os.environ.get(ENV)
    os.environ[ENV] = "off"                # the environment: forked readers inherit it
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(ENV, None)
        else:
            os.environ[ENV] = before


def _folder(kind: str) -> Path | None:
    top = directory()
    return None if top is None else top / kind


def load(kind: str, key: str) -> dict[str, np.ndarray] | None:
    """The arrays stored under ``key`` (a sha256 hex digest), or None: absent, off, or any entry
    that does not read back whole as its own key's."""
    folder = _folder(kind)
    if folder is None:
        return None
    from mvbench.fileio import read_bytes

    path = folder / f"{key}.npz"
    try:
        with np.load(io.BytesIO(read_bytes(path)), allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
        if str(arrays.pop("_key")) != key:
            return None
        os.utime(path)                     # recently used: kept the longest
    except Exception:                      # noqa: BLE001 (absent, truncated, foreign: a miss)
        return None
    return arrays


def store(kind: str, key: str, arrays: dict[str, np.ndarray]) -> None:
    """Keep ``arrays`` under ``key``, written whole or not at all (a temporary file renamed into
    place); a cache that cannot be written is skipped."""
    folder = _folder(kind)
    if folder is None:
        return
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=folder)
        with os.fdopen(fd, "wb") as f:
            np.savez(f, _key=np.array(key), **arrays)
        os.replace(tmp, folder / f"{key}.npz")
        tmp = None
        _trim(folder)
    except OSError:
        pass
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def _trim(folder: Path) -> None:
    """Drop the least recently used entries of ``folder`` beyond :data:`LIMIT_BYTES` (only files
    named as entries are ever removed)."""
    entries = []
    for e in os.scandir(folder):
        if _ENTRY.fullmatch(e.name) and e.is_file(follow_symlinks=False):
            st = e.stat(follow_symlinks=False)
            entries.append((st.st_mtime, st.st_size, e.path))
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries):
        if total <= LIMIT_BYTES:
            break
        try:
            os.unlink(path)
        except OSError:
            pass
        total -= size
