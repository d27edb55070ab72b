"""forked.map_shares: a list of jobs computed by one forked child per processor, each on a
share balanced by the jobs' costs; the results in job order, as one process computes them; a
share whose child fails computed here; ``meanwhile`` here while the children compute; no child
(and no ``meanwhile``) with one processor or where other threads run."""
from __future__ import annotations

import os
import threading

import pytest

from mvbench.datasets import forked

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")


def _pid_and_square(x):
    return os.getpid(), x * x


def test_results_come_in_job_order_from_children(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 3)
    ran = []
    got = forked.map_shares(_pid_and_square, list(range(20)), [1] * 20, lambda: ran.append(os.getpid()))
    assert [v for _, v in got] == [x * x for x in range(20)]
    pids = {p for p, _ in got}
    assert len(pids) == 3 and os.getpid() not in pids            # three children, none of them us
    assert ran == [os.getpid()]                                   # meanwhile: here, once


def test_a_failed_share_is_computed_here(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 2)
    real = forked.start
    made = []

    def start(fn, *a):
        made.append(fn)
        if len(made) == 2:                                        # the second child dies at once
            pid = os.fork()
            if pid == 0:
                os._exit(1)
            r, w = os.pipe()
            os.close(w)
            return forked.Forked(pid, r, fn, a)
        return real(fn, *a)
    monkeypatch.setattr(forked, "start", start)
    got = forked.map_shares(_pid_and_square, list(range(10)), list(range(10)), None)
    assert [v for _, v in got] == [x * x for x in range(10)]
    assert os.getpid() in {p for p, _ in got}                     # the dead child's share: here


@pytest.mark.parametrize("why", ["one processor", "a thread"])
def test_no_children_no_meanwhile(monkeypatch, why):
    ran = []
    if why == "one processor":
        monkeypatch.setattr(forked, "_processors", lambda: 1)
        assert forked.map_shares(_pid_and_square, [1, 2, 3], [1, 1, 1], lambda: ran.append(1)) is None
    else:
        monkeypatch.setattr(forked, "_processors", lambda: 2)
        stop = threading.Event()
        t = threading.Thread(target=stop.wait)
        t.start()
        try:
            assert forked.map_shares(_pid_and_square, [1, 2, 3], [1, 1, 1], lambda: ran.append(1)) is None
        finally:
            stop.set()
            t.join()
    assert ran == []


def test_shares_are_balanced_by_cost():
    weights = [100, 1, 1, 1, 50, 50, 1, 1]
    shares = forked._balanced(weights, 2)
    assert sorted(i for s in shares for i in s) == list(range(8)) and all(s == sorted(s) for s in shares)
    loads = sorted(sum(weights[i] for i in s) for s in shares)
    assert loads == [103, 102] or loads == [102, 103]


def test_jobs_of_no_stated_cost_are_still_spread():
    shares = forked._balanced([0, 0, 0, 0], 2)
    assert sorted(len(s) for s in shares) == [2, 2]
