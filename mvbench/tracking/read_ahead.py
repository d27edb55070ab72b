"""The first prediction track file read in a forked child while the parent reads the ground
truth (``eval --track`` with ``--gt FILE``: parsing the two files is most of the command's time
after its imports, and they are independent).

Only a result crosses back: the table's columns, pickled through a pipe. A child that fails in
any way (the file is bad, a warning, the pipe breaks, the child dies) sends nothing, and the
parent then reads the file itself at the point where it always has, so an error is raised in the
same order as without the child (the ground truth's first), with the same message, and nothing
the child did is seen. Without ``os.fork`` (Windows) or a second processor the reading is
sequential.
"""
from __future__ import annotations

import os
import pickle
import signal
from pathlib import Path


class Forked:
    """``fn(*args)`` computed by a forked child; :meth:`result` collects it (or computes it
    here when the child gave nothing), :meth:`close` ends and reaps the child."""

    def __init__(self, pid: int, fd: int, fn, args: tuple):
        self.pid, self.fd, self.fn, self.args = pid, fd, fn, args

    def result(self):
        chunks = []
        try:
            while chunk := os.read(self.fd, 1 << 20):
                chunks.append(chunk)
        except OSError:
            chunks = []
        status = self._reap()
        if status == 0 and chunks:
            try:
                return pickle.loads(b"".join(chunks))
            except Exception:                       # a garbled result: computed here instead
                pass
        return self.fn(*self.args)

    def _reap(self) -> int | None:
        """The child's exit status (None if it was reaped already); closes the pipe."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        if self.pid is None:
            return None
        pid, self.pid = self.pid, None
        _, status = os.waitpid(pid, 0)
        return os.waitstatus_to_exitcode(status)

    def close(self) -> None:
        if self.pid is not None:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self._reap()


def start(fn, *args) -> Forked | None:
    """A child computing ``fn(*args)``; None where there is no fork or no second processor."""
    if not hasattr(os, "fork") or _processors() < 2:
        return None
    r, w = os.pipe()
    try:
        pid = os.fork()
    except OSError:
        os.close(r)
        os.close(w)
        return None
    if pid == 0:                                    # the child: a result or nothing, then out
        code = 1
        try:
            import warnings
            os.close(r)
            warnings.simplefilter("error")          # a warning is the parent's to give
            data = pickle.dumps(fn(*args), protocol=pickle.HIGHEST_PROTOCOL)
            with open(w, "wb") as f:
                f.write(data)
            code = 0
        except BaseException:
            pass
        finally:
            os._exit(code)
    os.close(w)
    return Forked(pid, r, fn, args)


def _processors() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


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
