"""The first prediction track file read in a forked child while the parent reads the ground
truth (``eval --track`` with ``--gt FILE``: parsing the two files is most of the command's time
after its imports, and they are independent).

Only the table's columns cross back (:mod:`mvbench.evaluation.files.forked`: a child that fails
in any way sends nothing, and the file is read here at its usual point, so errors keep their
order and message; without fork, a second processor, or with other threads running, the reading
is sequential).
"""
from __future__ import annotations

from pathlib import Path

from mvbench.evaluation.files.forked import Forked, start  # noqa: F401  (Forked: the children it keeps)


def table_columns(path, fmt: str):
    """(columns, keep_order) of the strict read of track file ``path`` (what crosses the pipe:
    the table is rebuilt from them in the parent, its arrays read-only)."""
    from mvbench.tracking.files import read_track_table

    t = read_track_table(path, fmt, grid=None, keep_order=False)
    return {c: t[c] for c in t.columns}, t.keep_order


class ReadAhead:
    """The first prediction file of ``eval --track`` being read by a child: :meth:`table` gives
    its TrackTable once, when asked for that file in that format; :meth:`close` ends the child."""

    def __init__(self, path: Path, fmt: str, child: Forked):
        self.path, self.fmt, self.child = path, fmt, child

    def table(self, path, fmt):
        if self.child is None or (path, fmt) != (self.path, self.fmt):
            return None
        from mvbench.tracking.tracks import TrackTable

        child, self.child = self.child, None
        cols, keep = child.result()
        return TrackTable(cols, keep)

    def close(self) -> None:
        if self.child is not None:
            self.child.close()
            self.child = None


def read_ahead(preds, o) -> ReadAhead | None:
    """The first prediction file of ``eval --track`` read ahead, when the ground truth is a
    file alone and the scoring strict (no grid needed, rows sorted); None otherwise, or when
    listing the predictions fails (that error is raised where it always is)."""
    from mvbench.errors import MvbenchError
    from mvbench.evaluation.files.predfiles import expand_preds
    from mvbench.tracking.files import FORMATS

    if o.gt is None or o.dataset is not None or o.root is not None or o.compat == "motmetrics":
        return None
    try:
        found = expand_preds(preds, exclude=[Path(o.gt)], formats=FORMATS)
    except MvbenchError:
        return None
    if not found:
        return None
    _, path, own = found[0]
    fmt = own or o.format
    child = start(table_columns, path, fmt)
    return None if child is None else ReadAhead(path, fmt, child)
