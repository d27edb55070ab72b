"""mvbench eval reads the first prediction file in a forked child while it reads the ground
truth (evaluation/files/ahead.py): the same report as reading in sequence, a bad file's error
after a bad ground truth's, the same message either way; no child where other threads run."""
from __future__ import annotations

import json
import os
import threading

import numpy as np
import pytest

from clirun import one_line_error
from mvbench.datasets import forked
from mvbench.evaluation.files import ahead
from mvbench.evaluation.run import evaluate_files

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")


@pytest.fixture
def pair(tmp_path):
    rng = np.random.default_rng(4)
    gt = rng.uniform(0, 20, (3000, 2))
    pred = gt + rng.normal(0, 0.1, gt.shape)
    lines = lambda a, score: "".join(f"{r // 10} {x!r} {y!r}" + (f" {s!r}" if score else "") + "\n"   # noqa: E731
                                     for r, ((x, y), s) in enumerate(zip(a.tolist(), rng.random(len(a)).tolist())))
    (tmp_path / "gt.txt").write_text(lines(gt, False))
    (tmp_path / "pred.txt").write_text(lines(pred, True))
    return tmp_path / "pred.txt", tmp_path / "gt.txt"


def _doc(pred, gt, tmp_path, name):
    out = tmp_path / name
    evaluate_files([str(pred)], gt=str(gt), score_column=4, bootstrap=20, json_out=str(out), unit="m")
    doc = json.loads(out.read_text())
    return doc["methods"]


def test_the_report_is_the_one_of_reading_in_sequence(pair, tmp_path, monkeypatch):
    pred, gt = pair
    started, real = [], forked.start

    def start(*a):
        child = real(*a)
        if a[0] is ahead.raw_table:
            started.append((a[1], child))
        return child
    monkeypatch.setattr(forked, "start", start)
    ahead_doc = _doc(pred, gt, tmp_path, "a.json")
    assert [p for p, _ in started] == [pred] and started[0][1] is not None     # a child read it
    monkeypatch.setattr(forked, "start", lambda *a: None)
    assert _doc(pred, gt, tmp_path, "b.json") == ahead_doc


def test_errors_keep_their_order_and_message(pair, tmp_path, monkeypatch):
    from mvbench.errors import MvbenchError

    pred, gt = pair
    pred.write_text(pred.read_text().replace("\n", "\n1 x 2 0.5\n", 1))
    args = ("eval", pred, "--gt", gt, "--unit", "m", "--score-column", "4")
    with_child = one_line_error(*args)                      # a subprocess: two processors, a child
    monkeypatch.setattr(forked, "start", lambda *a: None)
    with pytest.raises(MvbenchError) as e:
        evaluate_files([str(pred)], gt=str(gt), score_column=4, unit="m")
    assert "pred.txt:2:" in with_child and str(e.value) in with_child
    gt.write_text("0 1\n")                                  # a bad ground truth: its error first
    assert "gt.txt" in one_line_error(*args)


def test_no_child_where_other_threads_run(pair):
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert forked.start(ahead.raw_table, pair[0], "auto", {"score_column": 4}) is None
    finally:
        stop.set()
        t.join()
    child = forked.start(ahead.raw_table, pair[0], "auto", {"score_column": 4})
    assert child is not None and len(child.result().frame) == 3000


def test_the_nuscenes_block_computed_by_a_child_is_the_same(monkeypatch):
    """A scored report's nuScenes block is computed by a forked child while the rest is: the
    same numbers as computed here, and a child that fails changes nothing."""
    from mvbench.evaluation.scored import threshold_protocol as tp

    rng = np.random.default_rng(7)
    gt_f = np.repeat(np.arange(200), 8)
    gt_xy = rng.uniform(0, 20, (gt_f.size, 2))
    keep = rng.random(gt_f.size) < 0.9
    pr_f, pr_xy = gt_f[keep], gt_xy[keep] + rng.normal(0, 0.4, (keep.sum(), 2))
    score = np.round(rng.random(pr_f.size), 2)                         # ties in the scores
    made, real = [], forked.start
    monkeypatch.setattr(forked, "start", lambda *a: made.append(real(*a)) or made[-1])
    with_child = tp.scored_report(gt_f, gt_xy, pr_f, pr_xy, score)
    assert made and made[0] is not None
    monkeypatch.setattr(forked, "start", lambda *a: None)
    alone = tp.scored_report(gt_f, gt_xy, pr_f, pr_xy, score)
    monkeypatch.setattr(forked, "start", lambda fn, *a: forked.Forked(*_failed(fn, a)))     # exits at once
    failed = tp.scored_report(gt_f, gt_xy, pr_f, pr_xy, score)
    assert with_child["nuscenes"] == alone["nuscenes"] == failed["nuscenes"]
    assert with_child == alone == failed


def _failed(fn, args):
    """(pid, read end, fn, args) of a child that exits at once, sending nothing."""
    r, w = os.pipe()
    os.close(w)
    pid = os.fork()
    if pid == 0:
        os._exit(1)
    return pid, r, fn, args


@pytest.mark.parametrize("threshold", [None, 0.5])
def test_the_strict_evaluation_by_a_child_is_the_same(pair, tmp_path, monkeypatch, threshold):
    """The strict evaluation at the protocol's threshold is computed by a forked child while
    the scored report is: the JSON is the one computed here, and a failed child changes nothing."""
    pred, gt = pair
    kw = dict(gt=str(gt), score_column=4, bootstrap=20, unit="m", threshold=threshold)
    made, real = [], forked.start

    def start(fn, *a):
        child = real(fn, *a)
        if getattr(fn, "__name__", "") == "evaluate":
            made.append(child)
        return child
    monkeypatch.setattr(forked, "start", start)
    evaluate_files([str(pred)], json_out=str(tmp_path / "a.json"), **kw)
    assert made and made[0] is not None                          # a child evaluated it
    for fake in (lambda *a: None, lambda fn, *a: forked.Forked(*_failed(fn, a))):
        monkeypatch.setattr(forked, "start", fake)
        evaluate_files([str(pred)], json_out=str(tmp_path / "b.json"), force=True, **kw)
        a, b = (json.loads((tmp_path / n).read_text())["methods"] for n in ("a.json", "b.json"))
        assert a == b


def test_meanwhile_ends_a_child_never_asked_and_computes_here_without_one(monkeypatch):
    import time

    with forked.meanwhile(time.sleep, 60) as job:
        pid = job.pid
        assert pid is not None and pid != os.getpid()
    with pytest.raises(ProcessLookupError):                     # killed and reaped on leaving
        os.kill(pid, 0)
    monkeypatch.setattr(forked, "start", lambda *a: None)
    with forked.meanwhile(os.getpid) as job:
        assert job.result() == os.getpid()                      # computed here, when asked
