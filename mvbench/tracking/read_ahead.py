"""The first prediction track file read in a forked child while the parent reads the ground
truth (``eval --track`` with ``--gt FILE``: parsing the two files is most of the command's time
after its imports, and they are independent).

Only the table's columns cross back (:mod:`mvbench.datasets.forked`: a child that fails
in any way sends nothing, and the file is read here at its usual point, so errors keep their
order and message; without fork, a second processor, or with other threads running, the reading
is sequential).
"""
from __future__ import annotations

from pathlib import Path

from mvbench.evaluation.files.ahead import FirstFile, first_prediction
from mvbench.datasets.forked import start


def table_columns(path, fmt: str):
    """(columns, keep_order) of the strict read of track file ``path`` (what crosses the pipe:
    the table is rebuilt from them in the parent, its arrays read-only)."""
    from mvbench.tracking.files import read_track_table

    t = read_track_table(path, fmt, grid=None, keep_order=False)
    return {c: t[c] for c in t.columns}, t.keep_order


class ReadAhead(FirstFile):
    """The first prediction file of ``eval --track`` being read by a child: :meth:`table` gives
    its TrackTable once, when asked for that file in that format; :meth:`close` ends the child."""

    def table(self, path, fmt):
        got = self.value(path, fmt)
        if got is None:
            return None
        from mvbench.tracking.tracks import TrackTable

        cols, keep = got
        return TrackTable(cols, keep)


def read_ahead(preds, o) -> ReadAhead | None:
    """The first prediction file of ``eval --track`` read ahead, when the ground truth is a
    file alone and the scoring strict (no grid needed, rows sorted); None otherwise, or when
    listing the predictions fails (that error is raised where it always is)."""
    from mvbench.tracking.files import FORMATS

    if o.gt is None or o.dataset is not None or o.root is not None or o.compat == "motmetrics":
        return None
    first = first_prediction(preds, o.format, [Path(o.gt)], FORMATS)
    child = None if first is None else start(table_columns, *first)
    return None if child is None else ReadAhead(*first, child)
