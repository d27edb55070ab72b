"""Paths as a user has them: ``$MVBENCH_DATA/...`` in recorded commands and files, expanded on use.

A file that records how it was made (a leaderboard run, a mask's ``.mask.json``) must not name a
folder of the machine that made it. Paths under ``$MVBENCH_DATA`` (the folder ``--dataset NAME``
resolves through, see :func:`mvbench.datasets.layout.find_dataset_root`) are recorded as
``$MVBENCH_DATA/<relative path>``; whoever re-runs the record expands them from their own
environment. Other paths are kept as they are (relative ones are relative to where the command ran).
"""
from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

from mvbench.errors import UsageError

#: the environment variable that names the folder holding the datasets (and released predictions)
DATA_ENV = "MVBENCH_DATA"
#: how a recorded path starts when it lies under $MVBENCH_DATA
DATA_PREFIX = "$" + DATA_ENV
_PREFIX_RE = re.compile(r"^(\$MVBENCH_DATA|\$\{MVBENCH_DATA\})(?=/|$)")


def data_dir() -> Path | None:
    """``$MVBENCH_DATA`` as a Path (None when unset or empty)."""
    v = os.environ.get(DATA_ENV)
    return Path(v) if v else None


def names_data_dir(recorded: str) -> bool:
    """Does ``recorded`` start with ``$MVBENCH_DATA`` (or ``${MVBENCH_DATA}``)?"""
    return bool(_PREFIX_RE.match(str(recorded)))


def _relative_to(path: str, base) -> str | None:
    """``path`` relative to ``base`` (posix), through symbolic links too; None when outside it."""
    try:
        return Path(os.path.abspath(path)).relative_to(Path(os.path.abspath(base))).as_posix()
    except ValueError:
        try:
            return Path(path).resolve().relative_to(Path(base).resolve()).as_posix()
        except (ValueError, OSError):
            return None


def portable_path(path, base=None) -> str:
    """``$MVBENCH_DATA/<rel>`` when ``path`` lies under ``$MVBENCH_DATA``; else, with ``base`` (a
    folder that whoever re-runs the record works from, e.g. the repository root), an absolute
    ``path`` under ``base`` as relative to it; else ``path`` unchanged."""
    s = str(path)
    if not s or names_data_dir(s):
        return s
    d = data_dir()
    rel = _relative_to(s, d) if d is not None else None
    if rel is not None:
        return DATA_PREFIX if rel == "." else f"{DATA_PREFIX}/{rel}"
    if base is not None and os.path.isabs(s):
        rel = _relative_to(s, base)
        if rel is not None and rel != ".":
            return rel
    return s


def expand_data_path(recorded: str) -> str:
    """A recorded path with ``$MVBENCH_DATA`` replaced by the environment's value.

    UsageError when the path needs ``$MVBENCH_DATA`` and it is not set.
    """
    s = str(recorded)
    m = _PREFIX_RE.match(s)
    if not m:
        return s
    base = data_dir()
    if base is None:
        raise UsageError(f"{s} names ${DATA_ENV}, which is not set",
                         hint=f"set {DATA_ENV} to the folder that holds the datasets (e.g. "
                              f"{DATA_PREFIX}/wildtrack) and the released prediction files")
    return str(base) + s[m.end():]


def _portable_word(word: str, base=None) -> str:
    if word.startswith("-") and "=" in word:
        flag, value = word.split("=", 1)
        return f"{flag}={_portable_word(value, base)}"
    if "=" in word and not word.startswith(("/", ".")):
        name, value = word.split("=", 1)          # NAME=PATH[@FORMAT] of mvbench eval
        p = portable_path(value, base)
        return f"{name}={p}" if p != value else word
    return portable_path(word, base) if ("/" in word or os.sep in word) else word


def _quote(word: str) -> str:
    """shlex quoting that leaves a leading ``$MVBENCH_DATA`` for the shell to expand."""
    head, eq, value = word.partition("=")
    if eq and not _PREFIX_RE.match(word) and _PREFIX_RE.match(value):     # NAME=$MVBENCH_DATA/...
        return shlex.quote(head + "=") + _quote(value)
    m = _PREFIX_RE.match(word)
    if m:
        rest = word[m.end():]
        return DATA_PREFIX + (shlex.quote(rest) if rest and shlex.quote(rest) != rest else rest)
    return shlex.quote(word)


def portable_command(command, base=None):
    """A recorded command line with every path under ``$MVBENCH_DATA`` written as ``$MVBENCH_DATA/...``
    (and, with ``base``, absolute paths under it relative to it: :func:`portable_path`).

    A string is split and re-joined with shell quoting (``$MVBENCH_DATA`` left unquoted, so the line
    can be pasted into a shell); a list of words is mapped word by word.
    """
    if isinstance(command, list):
        return [_portable_word(str(w), base) for w in command]
    try:
        words = shlex.split(str(command))
    except ValueError:
        return command
    new = [_portable_word(w, base) for w in words]
    return command if new == words else shell_join(new)


def shell_join(words) -> str:
    """Words as one shell line (shlex quoting, a leading ``$MVBENCH_DATA`` left for the shell)."""
    return " ".join(_quote(str(w)) for w in words)
