"""forked.map_shares: a list of jobs computed by forked children, one per processor, taking
the jobs in turn from one queue (heaviest first), then by this process too once ``meanwhile`` has
run here; the results in job order, as one process computes them; a job whose child fails, or
that warns, computed here in job order; no child (and no ``meanwhile``) with one processor or
where other threads run."""
from __future__ import annotations

import os
import threading
import time
import warnings

import pytest

from mvbench.datasets import forked

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")


def _pid_and_square(x):
    return os.getpid(), x * x


def _slow_square(x):
    time.sleep(0.01)
    return os.getpid(), x * x


def test_results_come_in_job_order_from_children(monkeypatch, tmp_path):
    monkeypatch.setattr(forked, "_processors", lambda: 3)
    parent, ran = os.getpid(), []

    def square_once_three_take_turns(x):           # a child's first job waits until three have one
        if os.getpid() != parent:
            (tmp_path / str(os.getpid())).touch()
            end = time.monotonic() + 20
            while len(list(tmp_path.iterdir())) < 3 and time.monotonic() < end:
                time.sleep(0.005)
        return os.getpid(), x * x
    got = forked.map_shares(square_once_three_take_turns, list(range(30)), [1] * 30,
                            lambda: (ran.append(os.getpid()), time.sleep(0.2)))
    assert [v for _, v in got] == [x * x for x in range(30)]
    pids = {p for p, _ in got}
    assert len(pids - {parent}) == 3                              # three children took turns
    assert ran == [parent]                                        # meanwhile: here, once


def test_this_process_takes_turns_after_meanwhile(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 2)
    got = forked.map_shares(_slow_square, list(range(40)), [1] * 40, None)
    assert [v for _, v in got] == [x * x for x in range(40)]
    assert os.getpid() in {p for p, _ in got}                     # no meanwhile: here from the start


def test_the_jobs_of_a_child_that_dies_are_computed_here(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 2)
    parent = os.getpid()

    def dies_on_seven(x):
        if x == 7 and os.getpid() != parent:
            os._exit(3)                                           # a child killed mid-way
        return _slow_square(x)
    got = forked.map_shares(dies_on_seven, list(range(20)), [1] * 20, lambda: time.sleep(0.3))
    assert [v for _, v in got] == [x * x for x in range(20)]
    assert got[7][0] == parent


def test_a_child_that_cannot_start_leaves_the_jobs_to_the_others(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 3)
    real, made = forked.start, []

    def start(fn, *a):
        made.append(fn)
        return real(fn, *a) if len(made) == 1 else None
    monkeypatch.setattr(forked, "start", start)
    got = forked.map_shares(_pid_and_square, list(range(10)), [1] * 10, None)
    assert [v for _, v in got] == [x * x for x in range(10)]


def test_a_job_that_warns_is_done_here_in_job_order(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 2)

    def warns_on_odd(x):
        if x % 2:
            warnings.warn(f"job {x}")
        return x
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        got = forked.map_shares(warns_on_odd, list(range(8)), [1] * 8, None)
    assert got == list(range(8))
    assert [str(w.message) for w in shown] == ["job 1", "job 3", "job 5", "job 7"]   # once each, in order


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


def test_jobs_are_taken_heaviest_first():
    assert forked._batches([1, 100, 0, 50, 50]) == [[1], [3], [4], [0], [2]]    # no stated cost: 1


def test_many_jobs_go_in_batches_of_neighbouring_turns(monkeypatch):
    monkeypatch.setattr(forked, "QUEUE_MOST", 4)
    b = forked._batches([1] * 10)
    assert len(b) <= 4 and [i for x in b for i in x] == list(range(10))
    monkeypatch.setattr(forked, "_processors", lambda: 2)
    got = forked.map_shares(_pid_and_square, list(range(10)), [1] * 10, None)
    assert [v for _, v in got] == [x * x for x in range(10)]


def test_the_first_failing_job_in_job_order_raises(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 2)

    def fails_on_3_and_8(x):
        time.sleep(0.01 if x < 8 else 0)
        if x in (3, 8):
            raise ValueError(f"job {x}")
        return x
    for _ in range(3):                                            # whoever takes 3 and 8, 3's error
        with pytest.raises(ValueError, match="job 3"):
            forked.map_shares(fails_on_3_and_8, list(range(12)), list(range(12)), None)


def test_a_job_that_fails_only_in_a_child_is_done_here(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 2)
    parent = os.getpid()

    def fails_in_children_on_even(x):
        if x % 2 == 0 and os.getpid() != parent:
            raise RuntimeError("a child's trouble")
        return _slow_square(x)
    got = forked.map_shares(fails_in_children_on_even, list(range(12)), [1] * 12, lambda: time.sleep(0.2))
    assert [v for _, v in got] == [x * x for x in range(12)]
    assert all(got[i][0] == parent for i in range(0, 12, 2))


def test_a_queue_that_does_not_fit_the_pipe_means_no_children(monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 2)
    real = os.write
    monkeypatch.setattr(forked.os, "write", lambda fd, data: real(fd, data[:4]))   # room for one entry only
    ran = []
    assert forked.map_shares(_pid_and_square, list(range(5)), [1] * 5, lambda: ran.append(1)) is None
    assert ran == []
