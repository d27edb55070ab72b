"""The first prediction file of ``mvbench eval`` read by a forked child while the ground truth
is read (:mod:`mvbench.evaluation.files.forked`): the two reads are independent, and on a
150 000-row pair each is a tenth of the command. The child's RawTable is used only for that
file in that format; a child that failed gives nothing, and the file is read at its usual point
(its error, if any, raised there: after the ground truth's)."""
from __future__ import annotations

from pathlib import Path

from mvbench.errors import MvbenchError


def raw_table(path, fmt: str, layout_opts: dict):
    """What :func:`mvbench.evaluation.run._score_file` reads of ``path``: its RawTable."""
    from mvbench.evaluation.files.layouts import resolve_layout
    from mvbench.evaluation.files.readers import read_raw

    return read_raw(path, resolve_layout(fmt, path, **layout_opts))


class FirstFile:
    """The child reading the first prediction file; :meth:`raw` gives its table once."""

    def __init__(self, path: Path, fmt: str, child):
        self.path, self.fmt, self.child = path, fmt, child

    def raw(self, path, fmt):
        """The RawTable of ``path`` read as ``fmt`` if that is the file being read, else None."""
        if self.child is None or (Path(path), fmt) != (self.path, self.fmt):
            return None
        child, self.child = self.child, None
        return child.result()

    def close(self) -> None:
        if self.child is not None:
            self.child.close()
            self.child = None


def read_first_ahead(preds, exclude, fmt: str, layout_opts: dict) -> FirstFile | None:
    """The first file of ``preds`` being read by a child; None without a child, or when listing
    the files fails (that error is raised where it always is)."""
    from mvbench.evaluation.files.forked import start
    from mvbench.evaluation.files.predfiles import expand_preds

    try:
        found = expand_preds(preds, exclude=exclude)
    except MvbenchError:
        return None
    if not found:
        return None
    _, path, own = found[0]
    child = start(raw_table, path, own or fmt, layout_opts)
    return None if child is None else FirstFile(Path(path), own or fmt, child)
