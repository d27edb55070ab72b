"""eval --track reads the first prediction file in a forked child (tracking/read_ahead.py): the
same numbers, the errors in the same order as reading in sequence, a failing child changes
nothing, and without fork the reading is sequential."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from clirun import one_line_error
from mvbench.datasets import forked
from mvbench.tracking import read_ahead
from mvbench.tracking.eval_files import evaluate_tracks
from mvbench.tracking.files import read_track_table

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")


def _tracks(path, seed, rows=3000):
    rng = np.random.default_rng(seed)
    lines = [f"{r // 10},{r % 10},{x!r},{y!r}" for r, (x, y) in enumerate(rng.uniform(0, 20, (rows, 2)).tolist())]
    path.write_text("frame,id,x,y\n" + "\n".join(lines) + "\n")
    return path


def _metrics(pred, gt):
    r = evaluate_tracks([str(pred)], gt=str(gt), bootstrap=0)
    return {k: v for k, v in r.methods[0].metrics.items()}


@pytest.fixture
def pair(tmp_path):
    return _tracks(tmp_path / "pred.csv", 1), _tracks(tmp_path / "gt.csv", 0)


def test_the_child_reads_what_the_parent_would(pair, monkeypatch):
    pred, _ = pair
    child = read_ahead.start(read_ahead.table_columns, pred, "auto")
    assert child is not None
    cols, keep = child.result()
    want = read_track_table(pred)
    assert keep == want.keep_order and list(cols) == want.columns
    assert all(np.array_equal(cols[c], want[c]) and cols[c].dtype == want[c].dtype for c in cols)
    t = read_ahead.ReadAhead(pred, "auto", read_ahead.start(read_ahead.table_columns, pred, "auto"))
    assert t.table(pred, "json") is None                       # another format: not this read
    table = t.table(pred, "auto")
    assert not table["x"].flags.writeable and t.table(pred, "auto") is None      # once


def test_numbers_are_those_of_the_sequential_read(pair, monkeypatch):
    pred, gt = pair
    calls = []
    real = read_ahead.start
    monkeypatch.setattr(read_ahead, "start", lambda *a: calls.append(a) or real(*a))
    forked = _metrics(pred, gt)
    assert len(calls) == 1
    monkeypatch.setattr(read_ahead, "start", lambda *a: None)
    assert json.dumps(forked, sort_keys=True) == json.dumps(_metrics(pred, gt), sort_keys=True)


def _die(*_):
    os._exit(3)


def _killed(*_):
    os.kill(os.getpid(), 9)


@pytest.mark.parametrize("how", [_die, _killed])
def test_a_failing_child_leaves_the_work_to_the_parent(how):
    parent = os.getpid()

    def fn(x):
        if os.getpid() != parent:
            how()
        return x * 2
    child = read_ahead.start(fn, 21)
    assert child.result() == 42


def test_a_garbled_result_is_computed_again():
    parent = os.getpid()
    child = read_ahead.start(lambda: "child" if os.getpid() != parent else "parent")
    assert child.result() == "child"
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.write(w, b"not a pickle")
        os._exit(0)
    os.close(w)
    assert forked.Forked(pid, r, lambda: "parent", ()).result() == "parent"


def test_close_ends_and_reaps_the_child():
    import time
    child = read_ahead.start(time.sleep, 60)
    pid = child.pid
    child.close()
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)


def test_a_warning_in_the_child_is_the_parents_to_give():
    import warnings

    def fn():
        warnings.warn("careful")
        return 1
    child = read_ahead.start(fn)
    with pytest.warns(UserWarning, match="careful"):
        assert child.result() == 1


def test_errors_come_in_the_sequential_order(tmp_path):
    """GT's error first when both files are bad; the prediction's, naming its line, when only it is."""
    gt = _tracks(tmp_path / "gt.csv", 0)
    pred = _tracks(tmp_path / "pred.csv", 1)
    bad_pred = tmp_path / "bad_pred.csv"
    bad_pred.write_text(pred.read_text().replace("\n5,", "\n5,x", 1))
    bad_gt = tmp_path / "bad_gt.csv"
    bad_gt.write_text(gt.read_text().replace("\n7,", "\n7,7,", 1))
    line = one_line_error("eval", bad_pred, "--track", "--gt", bad_gt, "--bootstrap", "0")
    assert "bad_gt.csv:72" in line, line
    line = one_line_error("eval", bad_pred, "--track", "--gt", gt, "--bootstrap", "0")
    assert "bad_pred.csv:52" in line and "not a plain decimal" in line, line


def test_without_fork_the_reading_is_sequential(pair, monkeypatch):
    pred, gt = pair
    want = _metrics(pred, gt)
    monkeypatch.delattr(os, "fork")
    assert read_ahead.start(read_ahead.table_columns, pred, "auto") is None
    assert _metrics(pred, gt) == want


def test_one_processor_reads_in_sequence(pair, monkeypatch):
    monkeypatch.setattr(forked, "_processors", lambda: 1)
    assert read_ahead.start(read_ahead.table_columns, pair[0], "auto") is None
