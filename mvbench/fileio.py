"""Safe file reading and writing shared by every tool.

Writing: never overwrite without --force, never half-write, never replace anything but a regular
file (a FIFO, a device, a folder or a symbolic link is refused even with --force), never create a
missing parent folder behind the user's back; ``-`` is standard output.
Reading: only regular files (a FIFO would block forever, a device never ends); a dangling or
looping link is an error that names it.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import stat
import sys
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Mapping

from mvbench.errors import OutputExistsError, UsageError

STDOUT = "-"
_UMASK_LOCK = threading.Lock()  # os.umask can only be read by setting it: one thread at a time


def is_stdout(path) -> bool:
    """True when ``path`` is ``-`` (standard output)."""
    return path is not None and str(path) == STDOUT


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def check_writable(path: str | os.PathLike, force: bool = False, parents: bool = False) -> Path:
    """Refuse anything but a new path in an existing folder, or (with ``force``) a regular file.

    Raises OutputExistsError for an existing file without ``force`` and UsageError for a special
    file, a symbolic link or a missing parent folder (``parents``: allowed, and created by
    ``atomic_open``, for writers that own a whole tree such as a dataset layout); returns the path as a Path.
    """
    p = Path(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise UsageError(f"cannot write here: {e.strerror}", p) from None
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise UsageError("is a symbolic link; refusing to replace it", p,
                             hint="write to the file it points to, or remove the link")
        if not stat.S_ISREG(st.st_mode):
            raise UsageError(f"is {_kind(st.st_mode)}; only regular files are written", p,
                             hint="use - for standard output")
        if not force:
            raise OutputExistsError("already exists; refusing to overwrite", p, hint="pass --force to replace it")
    parent = p.parent
    if parents and not os.path.lexists(parent):
        return p                      # created by atomic_open(parents=True)
    if not parent.is_dir():
        raise UsageError(f"the folder {str(parent)!r} does not exist", p, hint="create it first")
    return p


def _identity(path) -> tuple[str, tuple | None]:
    """(resolved path, (device, inode) of the file if it exists): two names of one file share one."""
    try:
        st = os.stat(path)
        node = (st.st_dev, st.st_ino)
    except (OSError, ValueError):
        node = None
    return os.path.realpath(os.fspath(path)), node


def _same(a: tuple, b: tuple) -> bool:
    return a[0] == b[0] or (a[1] is not None and a[1] == b[1])


def _linked_into(ident: tuple, folder: str) -> bool:
    """Whether an existing file with other hard links is one of the files under ``folder``."""
    if ident[1] is None or os.stat(ident[0]).st_nlink < 2:
        return False
    for top, _, names in os.walk(folder):
        for n in names:
            try:
                st = os.lstat(os.path.join(top, n))
            except OSError:
                continue
            if (st.st_dev, st.st_ino) == ident[1]:
                return True
    return False


def _paths(value) -> list:
    """An input's paths: one path, or an iterable of them; None and '' are left out."""
    if value is None or value == "":
        return []
    if isinstance(value, (str, os.PathLike)):
        return [value]
    return [v for v in value if v is not None and v != ""]


def check_outputs(outputs: Mapping[str, object], inputs: Mapping[str, object] | None = None,
                  force: bool = False, parents: bool = False) -> None:
    """The checks every command runs on all its outputs before it writes any of them.

    ``outputs``: option -> path (None: not written; ``-``: standard output). ``inputs``: what the
    run reads, label -> a path or paths (files, or folders such as a dataset). Refuses, with or
    without ``force``, two outputs that are one file and an output that is an input (same
    resolved path or same inode, so links and hard links count) or an existing file inside an
    input folder; then each output must be writable (:func:`check_writable`).
    """
    seen: list[tuple[str, tuple]] = []
    for opt, path in outputs.items():
        if path is None or path == "" or is_stdout(path):
            continue
        ident = _identity(path)
        for other, oid in seen:
            if _same(ident, oid):
                raise UsageError(f"{other} and {opt} both write to {str(path)!r}", hint="give each output its own path")
            for (a, x), (b, y) in (((other, oid[0]), (opt, ident[0])), ((opt, ident[0]), (other, oid[0]))):
                if y.startswith(x.rstrip(os.sep) + os.sep):      # one output is the folder of another
                    raise UsageError(f"{a} and {b} both write to {x!r} ({a} as a file, {b} as the folder of "
                                     f"{y!r})", hint="give each output its own path")
        seen.append((opt, ident))
    stdout = [o for o, p in outputs.items() if is_stdout(p)]
    if len(stdout) > 1:
        raise UsageError(f"{stdout[0]} and {stdout[1]} both write to '-'", hint="give each output its own path")
    for label, value in (inputs or {}).items():
        for src in _paths(value):
            sid = _identity(src)
            folder = os.path.isdir(sid[0])
            for opt, oid in seen:
                inside = folder and (oid[0].startswith(sid[0].rstrip(os.sep) + os.sep) and os.path.lexists(oid[0])
                                     or _linked_into(oid, sid[0]))
                if _same(oid, sid) or inside:
                    what = f"a file of the input folder {str(src)!r} ({label})" if inside else f"the input {label}"
                    raise UsageError(f"{opt} {str(outputs[opt])!r} is {what}; an output never replaces an input",
                                     hint="write the output somewhere else")
    for opt, path in outputs.items():
        if path is not None and path != "" and not is_stdout(path):
            check_writable(path, force, parents)


@contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", force: bool = False, parents: bool = False):
    """Open a temporary file beside ``path``; rename it onto ``path`` only if the block succeeds.

    ``-`` yields standard output (text or binary by ``mode``).
    """
    if is_stdout(path):
        stream = sys.stdout.buffer if "b" in mode else sys.stdout
        yield stream
        stream.flush()
        return
    p = check_writable(path, force, parents)
    if parents:
        p.parent.mkdir(parents=True, exist_ok=True)
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": "\n"})) as f:
            yield f
        # mkstemp creates 0600 files; give the result the permissions a plain open() would
        with _UMASK_LOCK:
            umask = os.umask(0)
            os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        check_writable(p, force)      # still a regular file or absent: never replace a node made meanwhile
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_text(path, text: str, force: bool = False, parents: bool = False) -> Path:
    with atomic_open(path, "w", force, parents) as f:
        f.write(text)
    return Path(path)


def write_bytes(path, data: bytes, force: bool = False, parents: bool = False) -> Path:
    with atomic_open(path, "wb", force, parents) as f:
        f.write(data)
    return Path(path)


def dumps_json(obj) -> str:
    """Deterministic JSON text (sorted keys, 2-space indent, trailing newline)."""
    return json.dumps(obj, indent=2, sort_keys=True) + "\n"


def write_json(path, obj, force: bool = False, parents: bool = False) -> Path:
    """Deterministic JSON (sorted keys, 2-space indent, trailing newline), written atomically."""
    return write_text(path, dumps_json(obj), force, parents)


def write_json_and_array(path_json, path_npy, array, doc, force: bool = False) -> Path:
    """A JSON document and the ``.npy`` array it names (masks, densities): both paths checked
    before either is written, the array first and the JSON last, each atomically, so a reader
    never finds a JSON whose array is missing or half-written."""
    import numpy as np
    check_writable(path_json, force)
    check_writable(path_npy, force)
    with atomic_open(path_npy, "wb", force=True) as f:
        np.save(f, array, allow_pickle=False)
    return write_json(path_json, doc, force=True)


def prepare_dir(path: str | os.PathLike, force: bool = False, what: str = "output folder") -> Path:
    """An output folder that the command owns: created if absent (its parent must exist)."""
    p = Path(path)
    if p.is_symlink() and not p.exists():
        raise UsageError("is a dangling symbolic link", p)
    if p.exists():
        if not p.is_dir():
            raise UsageError(f"{what} exists and is not a folder", p)
        return p
    if not p.parent.is_dir():
        raise UsageError(f"the folder {str(p.parent)!r} does not exist", p, hint="create it first")
    p.mkdir()
    return p


# ----------------------------------------------------------------------------------------------
def check_readable(path: str | os.PathLike, what: str = "file") -> Path:
    """A regular file that exists (links followed); else a one-line UsageError naming it."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        if os.path.islink(p):
            raise UsageError(f"{what} is a dangling symbolic link", p) from None
        raise UsageError(f"{what} not found", p) from None
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise UsageError(f"{what} is a symbolic link that loops", p) from None
        raise UsageError(f"cannot read {what}: {e.strerror}", p) from None
    if not stat.S_ISREG(st.st_mode):
        raise UsageError(f"{what} is {_kind(st.st_mode)}; only regular files are read", p)
    if not os.access(p, os.R_OK):
        raise UsageError(f"cannot read {what}: permission denied", p)
    return p


def read_bytes(path, what: str = "file") -> bytes:
    """The bytes of a regular file (see ``check_readable``, whose message any other entry gets)."""
    data = _read_regular(path)             # the common case: one open, one fstat, reads to the end
    if data is not None:
        return data
    p = check_readable(path, what)
    try:
        return p.read_bytes()
    except OSError as e:
        raise UsageError(f"cannot read {what}: {e.strerror}", p) from None


def read_many(paths: list, what: str = "file") -> list[bytes]:
    """``[read_bytes(p, what) for p in paths]``, opening the files of one folder relative to it
    (a folder of 6 000 annotation files: the path is resolved once, not once per file)."""
    out, folder, dfd = [], None, None
    try:
        for p in paths:
            parent, name = os.path.split(os.fspath(p))
            if parent != folder:
                if dfd is not None:
                    os.close(dfd)
                folder, dfd = parent, _open_folder(parent)
            data = None if dfd is None else _read_regular(name, dfd)
            out.append(read_bytes(p, what) if data is None else data)
    finally:
        if dfd is not None:
            os.close(dfd)
    return out


def _open_folder(path: str) -> int | None:
    if os.open not in os.supports_dir_fd:
        return None
    try:
        return os.open(path or ".", os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0))
    except (OSError, ValueError):
        return None


def _read_regular(path, dir_fd: int | None = None) -> bytes | None:
    """The bytes of ``path`` (relative to the folder ``dir_fd`` when given) when it opens as a
    regular file, else None (opened without blocking, so a FIFO is seen for what it is, not
    waited on)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
                     | getattr(os, "O_BINARY", 0), dir_fd=dir_fd)   # O_BINARY: Windows, else text mode
    except (OSError, TypeError, ValueError):
        return None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            return None
        size = st.st_size
        part = os.read(fd, size + 1)
        if len(part) == size:              # the common case: the whole file, as its size says
            return part
        parts = [part]
        while part:                        # a file that grows while read is read to its end
            part = os.read(fd, max(size + 1, 1 << 16))
            parts.append(part)
        return b"".join(parts)
    except OSError:
        return None
    finally:
        os.close(fd)


def read_text(path, what: str = "file") -> str:
    """UTF-8 text of a regular file; undecodable bytes are an error naming the byte offset."""
    from mvbench.errors import FormatError

    data = read_bytes(path, what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise FormatError(f"not UTF-8 text (byte {e.start})", path) from None


#: The longest line (bytes, newline excluded) that a text or CSV table may hold: a row of a
#: detection, ground-truth or 2D-detections table is a handful of numbers, and a line of a
#: million numbers is a wrong or damaged file that costs seconds and gigabytes to split.
MAX_LINE_BYTES = 4096


def check_line_lengths(data: bytes | str, path, what: str = "a table line") -> None:
    """FormatError naming the file and its first line longer than :data:`MAX_LINE_BYTES`;
    one vectorised pass over the newlines, before any parser splits the lines."""
    import numpy as np

    from mvbench.errors import FormatError

    if len(data) <= MAX_LINE_BYTES:
        return
    if isinstance(data, str):
        data = data.encode("utf-8", "surrogatepass")
    b = np.frombuffer(data, np.uint8)
    lengths = np.diff(np.r_[np.flatnonzero(b == 10), b.size], prepend=-1) - 1
    long = np.flatnonzero(lengths > MAX_LINE_BYTES)
    if long.size:
        i = int(long[0])
        raise FormatError(f"line of {int(lengths[i])} bytes, longer than the {MAX_LINE_BYTES} "
                          f"bytes {what} may have", path, i + 1,
                          hint="one record per line, a few numbers each: is this the right file?")


class _NotFinite(ValueError):
    """A JSON number token that is NaN, an infinity or overflows a float."""


def _reject_constant(name: str):
    raise _NotFinite(name)


def _finite_float(token: str) -> float:
    import math

    v = float(token)
    if not math.isfinite(v):
        raise _NotFinite(token)
    return v


def parse_json(text, path, error=None, label: str = "malformed JSON", finite: bool = False):
    """Parsed JSON ``text`` (str or bytes) of ``path``; every failure is one ``error`` (default
    FormatError) naming the file and, where known, the line: bad syntax, nesting too deep, an
    integer of more digits than Python converts, and with ``finite`` NaN / Infinity / overflowing
    numbers (which are not JSON)."""
    import json

    from mvbench.errors import FormatError

    error = error or FormatError
    try:
        if finite:
            return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float)
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise error(f"{label}: {e.msg} (column {e.colno})", path, e.lineno) from None
    except _NotFinite as e:
        token = str(e)
        t = text.decode("utf-8", "replace") if isinstance(text, bytes) else text
        at = t.find(token)
        raise error(f"{token} is not a valid JSON number (NaN and infinities are not JSON)", path,
                    t.count("\n", 0, at) + 1 if at >= 0 else None) from None
    except RecursionError:
        raise error(f"{label}: nested too deeply", path) from None
    except UnicodeDecodeError as e:
        raise error(f"not UTF-8 text ({e.reason})", path) from None
    except ValueError as e:          # e.g. an integer of more digits than Python converts
        raise error(f"{label}: {e}", path) from None


def read_json(path, what: str = "file", error=None, label: str = "malformed JSON", finite: bool = False):
    """:func:`parse_json` of a regular file read through :func:`read_text`."""
    return parse_json(read_text(path, what), path, error, label, finite)


def folder_entries(folder: str | os.PathLike, suffixes: Iterable[str] = ()) -> tuple[list[Path], list[str]]:
    """Regular files of a folder (sorted, hidden ones skipped, by suffix if given) and problems.

    Problems (dangling or looping links, unreadable or special entries with a matching suffix)
    come back as one-line messages naming the entry, so a method never silently disappears.
    """
    suff = tuple(s.lower() for s in suffixes)
    files, problems = [], []
    for q in sorted(Path(folder).iterdir()):
        if q.name.startswith(".") or (suff and q.suffix.lower() not in suff):
            continue
        if q.is_dir() and not q.is_symlink():
            continue
        try:
            check_readable(q)
        except UsageError as e:
            problems.append(str(e))
            continue
        files.append(q)
    return files, problems


def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(check_readable(path), "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
