"""Values computed by forked children while this process does something else: the first
prediction file read while the ground truth is (``eval``, ``eval --track``), the scored
evaluation's nuScenes block and strict evaluation, a collection's sequences read by a child per
processor taking them in turn (:func:`map_shares`).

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
import warnings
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


#: The most entries of a queue (4 bytes each: 4 KiB, the smallest buffer a pipe has, so it is
#: written whole before a child starts); more jobs go in this many batches of neighbouring turns
QUEUE_MOST = 1024


def map_shares(fn, jobs: list, weights: list, meanwhile=None) -> list | None:
    """``[fn(job) for job in jobs]`` computed by forked children, one per processor, that take
    the jobs in turn from one queue, heaviest first (``weights``: a cost per job; none stated
    counts 1), while ``meanwhile()`` (if given) runs here; then this process takes turns too,
    so the work stays balanced whatever each job costs and however the processors are shared.
    None where no child can start (nothing has run, ``meanwhile`` included: the caller
    computes in sequence). A job that fails or warns, wherever it ran, and the jobs of a child
    that dies, are done again here at the end, in job order: the first failing job's error is
    raised, and warnings are shown, as computing in sequence would. ``fn`` must change nothing
    outside (what a child changes is not seen). Lighter than a process pool: no pool, no
    threads; the queue is a pipe of job numbers, and each child sends its results once."""
    import gc

    n = min(_processors(), len(jobs))
    if n < 2:
        return None
    batches = _batches(weights)
    r, w = os.pipe()
    queue = b"".join(b.to_bytes(4, "little") for b in range(len(batches)))
    try:                                            # whole and closed before any child starts
        os.set_blocking(w, False)
        whole = os.write(w, queue) == len(queue)
    except OSError:                                 # a pipe with less room than ever seen: no children
        whole = False
    finally:
        os.close(w)
    if not whole:
        os.close(r)
        return None
    children = []
    gc.freeze()         # what the children inherit is not scanned (nor copied) by their collections
    try:
        for _ in range(n):
            child = start(_take, fn, jobs, batches, r)
            if child is None:
                break
            children.append(child)
        if not children:
            return None
        if meanwhile is not None:
            meanwhile()
        with warnings.catch_warnings():             # a job that warns is done again below
            warnings.simplefilter("error")
            done = dict(_take(fn, jobs, batches, r))
        for child in children:                      # each reaped as its result comes
            done.update(child.result())             # a failed child: nothing left in the queue, so []
        return [done[i] if i in done else fn(job) for i, job in enumerate(jobs)]
    finally:
        for child in children:
            child.close()
        os.close(r)
        gc.unfreeze()


def _take(fn, jobs: list, batches: list[list[int]], fd: int) -> list[tuple[int, object]]:
    """(job number, result) of each batch taken from the queue ``fd`` until it is empty; a job
    that fails or warns (warnings are errors here) is left out, to be done again in order."""
    out = []
    while len(entry := os.read(fd, 4)) == 4:        # 4 bytes: a pipe read is whole, one reader at a time
        for i in batches[int.from_bytes(entry, "little")]:
            try:
                out.append((i, fn(jobs[i])))
            except Exception:                       # noqa: BLE001 (raised again, in order, by the caller)
                pass
    return out


def _batches(weights: list) -> list[list[int]]:
    """The job numbers in the order they are taken, heaviest first (a job of no stated cost
    counts 1; equal costs in job order), in at most :data:`QUEUE_MOST` batches of neighbours."""
    cost = [max(float(w), 1.0) for w in weights]
    order = sorted(range(len(cost)), key=lambda i: -cost[i])
    size = -(-len(order) // QUEUE_MOST) or 1
    return [order[k:k + size] for k in range(0, len(order), size)]
