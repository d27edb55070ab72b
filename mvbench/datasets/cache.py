"""mvbench's cache of what it derives from input files, keyed by their content.

Parsing a dataset's annotation files is most of what loading it costs (a 53-sequence collection:
6 000 JSON files, seconds); the arrays parsed from them are kept here under a key that is the
sha256 of the files' bytes (and of whatever else the result depends on), so a second command on
the same files reads the arrays instead, and a changed file is a different key. An entry is
only ever a speed-up: a missing, unreadable, damaged or foreign entry is a miss, a cache that
cannot be written is skipped, and nothing outside the cache folder is touched.

Where: ``$MVBENCH_CACHE`` (a folder; ``off`` or ``0`` turns the cache off), else
``$XDG_CACHE_HOME/mvbench``, else ``~/.cache/mvbench``. Each kind of entry has its own
subfolder (``annotations-1/``: the version of what is parsed is in the name); the cache keeps
at most :data:`LIMIT_BYTES` per kind, dropping the least recently used entries. ``leaderboard
check`` does not use it (:func:`disabled`).

An entry (``<key>.arrays``) is one line naming the format, one line of JSON (the key, then each
array's name, dtype and shape) and the arrays' bytes one after the other: written and read
back without a zip archive (a collection's 53 entries: a fraction of ``numpy.savez``'s time).
Entries of the earlier ``.npz`` form are never read, and are dropped first when trimming.
"""
from __future__ import annotations

import json
import math
import os
import re
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

ENV = "MVBENCH_CACHE"
LIMIT_BYTES = 2 * 1024 ** 3
_OFF = {"", "0", "off", "no", "false", "none"}
_ENTRY = re.compile(r"[0-9a-f]{64}\.(arrays|npz)")    # .npz: the earlier form, only ever trimmed
SUFFIX = ".arrays"
_MAGIC = b"mvbench cache entry 1\n"
_KINDS = set("biuf")                       # numbers only: no objects, nothing pickled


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

    path = folder / f"{key}{SUFFIX}"
    try:
        arrays = unpack(read_bytes(path), key)
        if arrays is None:
            return None
        os.utime(path)                     # recently used: kept the longest
    except Exception:                      # noqa: BLE001 (absent, unreadable, foreign: a miss)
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
        data = pack(key, arrays)
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=SUFFIX, dir=folder)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, folder / f"{key}{SUFFIX}")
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


def pack(key: str, arrays: dict[str, np.ndarray]) -> bytes:
    """An entry's bytes: the format line, the JSON line, the arrays' bytes (C order)."""
    arrays = {name: np.ascontiguousarray(a) for name, a in arrays.items()}
    if any(a.dtype.kind not in _KINDS for a in arrays.values()):
        raise ValueError("a cache entry holds numbers only")
    head = json.dumps({"key": key, "arrays": [[n, a.dtype.str, list(a.shape)] for n, a in arrays.items()]})
    return b"".join([_MAGIC, head.encode("ascii"), b"\n", *(a.tobytes() for a in arrays.values())])


def unpack(data: bytes, key: str) -> dict[str, np.ndarray] | None:
    """The arrays of an entry's bytes ``data`` if it is whole and ``key``'s, else None (writable
    arrays over a copy of the bytes of their own)."""
    try:
        if not data.startswith(_MAGIC):
            return None
        end = data.index(b"\n", len(_MAGIC))
        head = json.loads(data[len(_MAGIC):end])
        if head["key"] != key:
            return None
        buf, pos, out = bytearray(data), end + 1, {}
        for name, dtype, shape in head["arrays"]:
            dt = np.dtype(dtype)
            if dt.kind not in _KINDS or not all(isinstance(n, int) and n >= 0 for n in shape):
                return None
            count = math.prod(shape)
            out[name] = np.frombuffer(buf, dt, count, pos).reshape(shape)
            pos += count * dt.itemsize
        return out if pos == len(data) else None
    except (ValueError, TypeError, KeyError, IndexError):
        return None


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
