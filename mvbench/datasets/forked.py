"""Values computed by forked children while this process does something else: the first
prediction file read while the ground truth is (``eval``, ``eval --track``), the scored
evaluation's nuScenes block and strict evaluation, a collection's sequences read one share
per processor (:func:`map_shares`).

Only a result crosses back: pickled through a pipe. A child that fails in any way (an error, a
warning, the pipe breaks, the child dies) sends nothing, and the parent then computes the value
itself at the point where it always has, so an error is raised in the same order as without the
child, with the same message, and nothing the child did is seen. Without ``os.fork`` (Windows),
a second processor, or where other threads run (a fork copies their locks, not them) there is
no child: :func:`start` answers None and the caller computes in sequence.
"""
from __future__ import annotations

import os
import pickle
import signal
import threading
from contextlib import contextmanager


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
    """A child computing ``fn(*args)``; None where there is no fork, no second processor, or
    other threads run."""
    if not hasattr(os, "fork") or _processors() < 2 or threading.active_count() > 1:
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


class _Here:
    """``fn(*args)`` computed in this process when asked for (where no child could start)."""

    def __init__(self, fn, args: tuple):
        self.fn, self.args = fn, args

    def result(self):
        return self.fn(*self.args)

    def close(self) -> None:
        """Nothing to end: no child."""


@contextmanager
def meanwhile(fn, *args):
    """A job computing ``fn(*args)``: a forked child (:func:`start`) or, where none starts, this
    process when :meth:`result` is called. Leaving the block ends a child never asked for."""
    job = start(fn, *args) or _Here(fn, args)
    try:
        yield job
    finally:
        job.close()


def _each(fn, jobs: list) -> list:
    return [fn(j) for j in jobs]


def map_shares(fn, jobs: list, weights: list, meanwhile=None) -> list | None:
    """``[fn(job) for job in jobs]`` computed by one forked child per processor, each child on
    a share of the jobs (shares balanced by ``weights``, a cost per job; each in job order),
    while ``meanwhile()`` (if given) runs here. None where no child can start (nothing has run,
    ``meanwhile`` included: the caller computes in sequence). A share whose child fails is
    computed here when collected. Lighter than a process pool: no pool, no queues, no
    threads; each child sends its share's results once."""
    n = min(_processors(), len(jobs))
    if n < 2:
        return None
    shares = _balanced(weights, n)
    children = []
    try:
        for share in shares:
            mine = [jobs[i] for i in share]
            child = start(_each, fn, mine)
            if child is None and not children:
                return None
            children.append(child or _Here(_each, (fn, mine)))
        if meanwhile is not None:
            meanwhile()
        out = [None] * len(jobs)
        for share, child in zip(shares, children):
            for i, value in zip(share, child.result()):
                out[i] = value
        return out
    finally:
        for child in children:
            child.close()


def _balanced(weights: list, n: int) -> list[list[int]]:
    """``n`` shares of the job indices, heaviest job first into the lightest share (a job of no
    stated cost counts 1); each share in job order."""
    cost = [max(float(w), 1.0) for w in weights]
    shares, load = [[] for _ in range(n)], [0.0] * n
    for i in sorted(range(len(cost)), key=lambda i: -cost[i]):
        k = load.index(min(load))
        shares[k].append(i)
        load[k] += cost[i]
    return [sorted(s) for s in shares if s]
