"""`leaderboard add` / `check` re-run the recorded evaluation: numbers it never recomputed are refused.

The attack: counts edited consistently (TP + 50, FP - 50, FN - 50; MODA,
precision and recall recomputed; CIs widened) pass every self-consistency check, so only a fresh
evaluation of the hashed prediction file catches them.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mvbench.errors import FormatError, MvbenchError, UsageError
from mvbench.leaderboard import add, check, collect, render
from mvbench.leaderboard.records import load_run, record_sha256, sha256_json

from conftest import need_data

REPO = Path(__file__).resolve().parents[1]
LB = REPO / "leaderboard"


@pytest.fixture(scope="module")
def strict_result(tmp_path_factory) -> Path:
    from mvbench.evaluation.run import evaluate_files
    root = need_data("wildtrack")
    pred = need_data("predictions", "mvdet_wildtrack", "test-demo.txt")
    doc = evaluate_files([str(pred)], root=str(root), bootstrap=100, command="mvbench eval (test)").document()
    p = tmp_path_factory.mktemp("results") / "strict.json"
    p.write_text(json.dumps(doc, indent=1))
    return p


def _attack(result: dict) -> dict:
    """Counts edited consistently, metrics recomputed from them, CIs widened to hold the new values.

    TP + d, FP - d, FN - d with d = 50 or fewer when FP or FN is smaller.
    """
    m = result["methods"][0]
    c = m["counts"]
    d = min(50, c["FP"], c["FN"])
    c["TP"] += d
    c["FP"] -= d
    c["FN"] -= d
    n = c["N_gt"]
    m["metrics"]["MODA"] = 100.0 * (1 - (c["FP"] + c["FN"]) / n)
    m["metrics"]["precision"] = 100.0 * c["TP"] / (c["TP"] + c["FP"])
    m["metrics"]["recall"] = 100.0 * c["TP"] / n
    for k, (lo, hi) in m["ci"].items():
        v = m["metrics"][k]
        m["ci"][k] = [min(lo, v) - 1.0, max(hi, v) + 1.0]
    return result


def _write(tmp_path, doc, name="r.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def test_add_refuses_consistently_edited_counts(board, strict_result, tmp_path):
    src = json.loads(strict_result.read_text())
    tp = src["methods"][0]["counts"]["TP"]
    doc = _attack(src)
    with pytest.raises(FormatError, match=rf"counts\.TP is {doc['methods'][0]['counts']['TP']} but "
                                          rf"re-evaluation gives {tp}\b") as e:
        add(_write(tmp_path, doc), board)
    assert str(tmp_path / "r.json") in str(e.value)
    assert not (board / "runs").exists() or not list((board / "runs").iterdir())


def test_add_refuses_a_widened_ci_alone(board, strict_result, tmp_path):
    doc = json.loads(strict_result.read_text())
    lo, hi = doc["methods"][0]["ci"]["MODA"]
    doc["methods"][0]["ci"]["MODA"] = [lo - 0.5, hi]
    with pytest.raises(FormatError, match=r"ci\.MODA\.0 is .* but re-evaluation gives"):
        add(_write(tmp_path, doc), board)


def test_add_refuses_a_result_it_cannot_reevaluate(board, strict_result, tmp_path):
    pred = tmp_path / "det.txt"
    shutil.copy(need_data("predictions", "mvdet_wildtrack", "test-demo.txt"), pred)
    from mvbench.evaluation.run import evaluate_files
    doc = evaluate_files([str(pred)], root=str(need_data("wildtrack")), bootstrap=20).document()
    p = _write(tmp_path, doc)
    pred.unlink()
    with pytest.raises(UsageError, match="not found here"):
        add(p, board)


def _forge(run_path: Path) -> None:
    """Apply the attack to a committed run file and re-compute both of its hashes."""
    rec = json.loads(run_path.read_text())
    _attack(rec["result"])
    rec["result_sha256"] = sha256_json(rec["result"])
    rec["sha256"] = record_sha256(rec)
    run_path.write_text(json.dumps(rec, indent=2))


def test_check_fails_on_a_rehashed_run_with_consistently_edited_counts(board, strict_result):
    [p] = add(strict_result, board)
    render(board, chart=False)
    _forge(p)
    load_run(p)                                   # the hashes and the arithmetic are consistent...
    problems = check(board)
    assert any(str(p) in x and "counts.TP is" in x and "re-evaluation gives" in x for x in problems), problems
    r = subprocess.run([sys.executable, "-m", "mvbench", "leaderboard", "--board-dir", str(board), "check"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "counts.TP is" in r.stderr and "Traceback" not in r.stderr


def test_committed_runs_are_reproduced_by_reevaluation(data_env):
    from mvbench.leaderboard.check import reevaluation_problems
    boards, entries = collect(LB)
    assert reevaluation_problems(LB, entries) == []


def test_render_failure_leaves_the_old_rendering_whole(board, strict_result, monkeypatch):
    render(board, chart=False)
    before = {n: (board / n).read_bytes() for n in ("README.md", "index.html")}
    add(strict_result, board)                      # new data: every file would change

    import mvbench.leaderboard.chart as chart

    def broken(*a, **k):
        raise RuntimeError("chart crashed")
    monkeypatch.setattr(chart, "render_chart", broken)
    monkeypatch.setattr("mvbench.extras.require", lambda *a, **k: None)   # matplotlib or not: the chart fails
    with pytest.raises(RuntimeError, match="chart crashed"):
        render(board, chart=True)
    assert {n: (board / n).read_bytes() for n in before} == before
    assert not (board / "leaderboard.png").exists()
    assert sorted(p.name for p in board.iterdir()) == ["README.md", "boards.json", "index.html",
                                                       "published.csv", "runs"]


def test_chart_draws_a_ci_that_does_not_hold_its_value(board, strict_result):
    pytest.importorskip("matplotlib")
    [p] = add(strict_result, board)
    rec = json.loads(p.read_text())
    m = rec["result"]["methods"][0]
    m["ci"]["MODA"] = [m["metrics"]["MODA"] + 1.0, m["metrics"]["MODA"] + 2.0]   # forged, not re-checked by render
    rec["result_sha256"] = sha256_json(rec["result"])
    rec["sha256"] = record_sha256(rec)
    p.write_text(json.dumps(rec))
    written = render(board)
    assert {q.name for q in written} == {"README.md", "index.html", "leaderboard.png"}
    assert any("ci.MODA.0 is" in x for x in check(board))


def test_nan_in_a_result_is_an_error_naming_the_file(board, strict_result, tmp_path):
    text = strict_result.read_text()
    doc = json.loads(text)
    moda = json.dumps(doc["methods"][0]["metrics"]["MODA"])
    for bad in ("NaN", "Infinity", "-Infinity", "1e400"):
        p = tmp_path / f"bad-{bad}.json"
        p.write_text(text.replace(moda, bad, 1))
        with pytest.raises(FormatError, match="is not a valid JSON number") as e:
            add(p, board)
        assert str(p) in str(e.value)
    r = subprocess.run([sys.executable, "-m", "mvbench", "leaderboard", "--board-dir", str(board), "add",
                        str(tmp_path / "bad-NaN.json")], capture_output=True, text=True)
    assert r.returncode == 2 and str(tmp_path / "bad-NaN.json") in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_deeply_nested_result_is_an_error_naming_the_file(board, tmp_path):
    p = tmp_path / "deep.json"
    p.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(MvbenchError, match="nested too deeply") as e:
        add(p, board)
    assert str(p) in str(e.value)
