"""The first prediction file read before its turn, while the ground truth is read: by a forked
child (:mod:`mvbench.datasets.forked`) in ``mvbench eval`` and ``eval --track``, in this
process while forked readers read a collection's sequences. The two reads are independent, and
on a 150 000-row pair each is a tenth of the command. What was read is used only for that file
in that format; a child that failed gives nothing, and the file is read at its usual point (its
error, if any, raised there: after the ground truth's)."""
from __future__ import annotations

from pathlib import Path

from mvbench.errors import MvbenchError


def first_prediction(preds, fmt: str, exclude=(), formats=None, tree=None) -> tuple[Path, str] | None:
    """(the first prediction file of ``preds``, its format); None when there is none or listing
    them fails (that error is raised where it always is). The other arguments are
    :func:`~mvbench.evaluation.files.predfiles.expand_preds`'s."""
    from mvbench.evaluation.files.predfiles import expand_preds

    try:
        found = expand_preds(preds[:1], exclude=exclude, formats=formats, tree=tree)
    except MvbenchError:
        return None
    if not found:
        return None
    _, path, own = found[0]
    return Path(path), own or fmt


def raw_table(path, fmt: str, layout_opts: dict):
    """What :func:`mvbench.evaluation.run._score_file` reads of ``path``: its RawTable."""
    from mvbench.evaluation.files.layouts import resolve_layout
    from mvbench.evaluation.files.readers import read_raw

    return read_raw(path, resolve_layout(fmt, path, **layout_opts))


class FirstFile:
    """A child reading the first prediction file; :meth:`value` gives what it read, once."""

    def __init__(self, path: Path, fmt: str, child):
        self.path, self.fmt, self.child = Path(path), fmt, child

    def value(self, path, fmt):
        """The child's result if ``path`` read as ``fmt`` is the file it reads, else None."""
        if self.child is None or (Path(path), fmt) != (self.path, self.fmt):
            return None
        child, self.child = self.child, None
        return child.result()

    def close(self) -> None:
        if self.child is not None:
            self.child.close()
            self.child = None


def read_first_ahead(preds, exclude, fmt: str, layout_opts: dict) -> FirstFile | None:
    """``mvbench eval``'s first prediction file being read by a child (its RawTable); None
    without a child or a file."""
    from mvbench.datasets.forked import start

    first = first_prediction(preds, fmt, exclude)
    child = None if first is None else start(raw_table, *first, layout_opts)
    return None if child is None else FirstFile(*first, child)
