"""Which prediction files a command line names: ``[NAME=]PATH[@FORMAT]`` arguments and folders of
methods -> (method name, file, format), shared by ``mvbench eval`` and ``mvbench eval --track``."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

from mvbench.errors import UsageError

PRED_SUFFIXES = (".txt", ".csv", ".json")


def expand_preds(preds: Sequence[str], exclude: Sequence[Path] = (),
                 formats: Sequence[str] | None = None, tree=None) -> list[tuple[str, Path, str | None]]:
    """PRED arguments -> [(method name, file, format or None)]: a folder holds one file per method.

    ``[NAME=]PATH[@FORMAT]``: ``NAME=`` names a method (default: the file stem, prefixed by its
    folder when two files share a stem); ``@FORMAT`` (a --format name) reads this file, or
    every file of this folder, with its own layout. In a folder, an entry that cannot be read
    (a dangling or looping link, a FIFO, no permission) is an error naming it: a method never
    silently disappears. ``formats``: the accepted @FORMAT names (default: the detection layouts).
    ``tree(folder)`` true: the folder is one method (a collection's tree of per-sequence files).
    """
    from mvbench.evaluation.files.layouts import ALIASES, PRESETS
    from mvbench.fileio import check_readable, folder_entries

    excl = {p.resolve() for p in exclude}
    items: list[tuple[str | None, Path, str | None]] = []
    for arg in preds:
        name, fmt = None, None
        s = str(arg)
        if "=" in s and not _lexists(s):
            name, s = s.split("=", 1)
        if "@" in s and not _lexists(s):
            head, tail = s.rsplit("@", 1)
            known = ("auto", *(formats or (*PRESETS, *ALIASES)))
            if tail.lower() in known:
                s, fmt = head, tail.lower()
            elif _lexists(head):
                raise UsageError(f"unknown format {tail!r} after '@' in {s!r}", head,
                                 hint="known formats: " + ", ".join(known))
        p = Path(s)
        if p.is_dir() and tree is not None and tree(p):
            items.append((name or p.name, p, fmt))
        elif p.is_dir():
            files, problems = folder_entries(p, PRED_SUFFIXES)
            if problems:
                raise UsageError(f"in a folder of methods: {problems[0]}"
                                 + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""),
                                 hint="fix or remove the entry, or pass the method files one by one")
            files = [q for q in files if q.resolve() not in excl]
            if not files:
                raise UsageError(f"no prediction files ({', '.join(PRED_SUFFIXES)}) in the folder", p)
            items += [(None, q, fmt) for q in files]
        elif _lexists(s):
            items.append((name, check_readable(p, "prediction file"), fmt))
        else:
            raise UsageError("prediction file not found", p)
    return _name_methods(items)


def _lexists(s: str) -> bool:
    return os.path.lexists(s)


def _name_methods(items) -> list[tuple[str, Path, str | None]]:
    stems: dict[str, int] = {}
    for n, p, _ in items:
        stems[p.stem] = stems.get(p.stem, 0) + 1
    out, seen = [], set()
    for n, p, f in items:
        nm = n or (p.stem if stems[p.stem] == 1 else f"{p.parent.name}/{p.stem}")
        if nm in seen:
            raise UsageError(f"two predictions are both named {nm!r}", p, hint="use NAME=PATH to name them")
        seen.add(nm)
        out.append((nm, p, f))
    return out
