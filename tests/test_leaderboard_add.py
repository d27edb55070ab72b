"""`mvbench leaderboard add`: real eval results go in; bad, foreign, edited or duplicate ones do not."""
from __future__ import annotations

import copy
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from mvbench.errors import FormatError, OutputExistsError, UsageError
from mvbench.leaderboard import add, collect, render
from mvbench.leaderboard.records import load_run, sha256_json

from conftest import need_data

REPO = Path(__file__).resolve().parents[1]
LB = REPO / "leaderboard"


def _eval(preds, **kw) -> dict:
    from mvbench.evaluation.run import evaluate_files
    kw.setdefault("bootstrap", 100)
    return evaluate_files([str(p) for p in preds], command="mvbench eval (test)", **kw).document()


@pytest.fixture(scope="module")
def wt_results(tmp_path_factory):
    """Real results for MVDet's released Wildtrack predictions: strict, matlab, masked, train split."""
    root = need_data("wildtrack")
    pred = need_data("predictions", "mvdet_wildtrack", "test-demo.txt")
    mask = need_data("wildtrack", "masks", "n_mask.npy")
    d = tmp_path_factory.mktemp("results")
    out = {
        "strict": _eval([pred], root=str(root)),
        "matlab": _eval([pred], root=str(root), compat="matlab"),
        "border": _eval([pred], root=str(root), mask=str(mask), mask_grid="mvchm-wildtrack", mask_mode="pred-only"),
    }
    paths = {}
    for k, doc in out.items():
        paths[k] = d / f"{k}.json"
        paths[k].write_text(json.dumps(doc, indent=1))
    return paths


def _write(tmp_path, doc, name="r.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def test_add_real_result_then_render(board, wt_results):
    [p] = add(wt_results["strict"], board, label="MVDet demo")
    assert p.parent == board / "runs" and p.name == "mvdet-demo-wildtrack-nomask-strict.json"
    run = load_run(p)
    src = json.loads(wt_results["strict"].read_text())
    from mvbench.leaderboard.provenance import portable_result
    # the run keeps the result, its data paths written as $MVBENCH_DATA/... (docs/leaderboard.md)
    from mvbench.leaderboard.command import eval_command
    # the command shown is rebuilt from the verified settings (tests/test_leaderboard_provenance.py)
    assert run.result == {**portable_result(src), "command": eval_command(run.result)} and run.board == "wildtrack-nomask"
    assert run.record["result_sha256"] == sha256_json(run.result)
    [e] = [e for e in collect(board)[1] if e.provenance == "computed"]
    assert e.metrics["MODA"] == pytest.approx(src["methods"][0]["metrics"]["MODA"])
    render(board, chart=False)
    text = (board / "README.md").read_text()
    lo, hi = src["methods"][0]["ci"]["MODA"]
    assert f"{src['methods'][0]['metrics']['MODA']:.1f} ({lo:.1f}–{hi:.1f})" in text


def test_board_is_chosen_from_the_settings(board, wt_results):
    [p] = add(wt_results["border"], board)
    assert load_run(p).board == "wildtrack-border"
    [p] = add(wt_results["matlab"], board)
    assert load_run(p).board == "wildtrack-nomask" and load_run(p).record["verified"]["frames"] == {
        "first": 1800, "last": 1995, "count": 40}


def test_duplicate_is_refused(board, wt_results):
    add(wt_results["strict"], board)
    with pytest.raises(UsageError, match="duplicate"):
        add(wt_results["strict"], board, name="another-name")
    with pytest.raises(UsageError, match="duplicate"):
        add(wt_results["strict"], board, force=True, name="x")
    # another run may not take an existing run's name without --force
    with pytest.raises(OutputExistsError):
        add(wt_results["matlab"], board, name="test-demo-wildtrack-nomask-strict")
    # the same predictions in another mode are a different run
    add(wt_results["matlab"], board)
    assert len(list((board / "runs").glob("*.json"))) == 2


def test_result_from_another_dataset_is_refused(board, tmp_path):
    pred = need_data("predictions", "mvdet_multiviewx_early", "test.txt")
    gt = need_data("predictions", "mvdet_multiviewx_early", "gt.txt")
    doc = _eval([pred], gt=str(gt), dataset="multiviewx")
    p = _write(tmp_path, doc)
    with pytest.raises(UsageError, match=r"dataset is 'multiviewx', the board's is 'wildtrack'"):
        add(p, board, board="wildtrack-nomask")
    [run] = add(p, board)  # it does fit the MultiviewX board
    assert load_run(run).board == "multiviewx"


def test_result_from_another_split_is_refused(board, tmp_path):
    root = need_data("wildtrack")
    gt = need_data("predictions", "mvdet_wildtrack", "gt-demo.txt")
    # score MVDet's GT file itself on the train split: a perfect but off-split result
    train = tmp_path / "train_only.txt"
    train.write_text("".join(l for l in gt.read_text().splitlines(True) if int(l.split()[0]) < 1800))
    doc = _eval([train], root=str(root), split="train")
    assert doc["settings"]["split"] == "train"
    with pytest.raises(UsageError, match=r"split is 'train', the board's is 'test'"):
        add(_write(tmp_path, doc), board, board="wildtrack-nomask")
    # in matlab mode the scored frames are the predicted ones: train frames are refused too
    doc = _eval([train], root=str(root), compat="matlab")
    with pytest.raises(UsageError, match=r"predicted frames 0\.\.1795 are not within"):
        add(_write(tmp_path, doc), board, board="wildtrack-nomask")


def test_partial_frame_result_is_refused(board, tmp_path):
    root = need_data("wildtrack")
    pred = need_data("predictions", "pedtr_mvdetr_fork_wildtrack", "run_2023-07-12_08-09-45_best_model.txt")
    doc = _eval([pred], root=str(root), compat="pyeval")
    with pytest.raises(UsageError, match="10 frames scored, the board's split has 40"):
        add(_write(tmp_path, doc), board, board="wildtrack-nomask")


def test_mask_must_be_the_boards(board, wt_results, tmp_path):
    with pytest.raises(UsageError, match="scored without a mask"):
        add(wt_results["strict"], board, board="wildtrack-border")
    with pytest.raises(UsageError, match="the board uses no mask"):
        add(wt_results["border"], board, board="wildtrack-nomask")
    # a different mask (one cell changed) is not the border mask
    import numpy as np
    m = np.load(need_data("wildtrack", "masks", "n_mask.npy"))
    m[0, 0] = 1 - m[0, 0]
    other = tmp_path / "other_mask.npy"
    np.save(other, m)
    doc = _eval([need_data("predictions", "mvdet_wildtrack", "test-demo.txt")], root=str(need_data("wildtrack")),
                mask=str(other), mask_grid="mvchm-wildtrack")
    with pytest.raises(UsageError, match="is not the board's 'mvchm-border' mask"):
        add(_write(tmp_path, doc), board, board="wildtrack-border")


def test_missing_fields_are_refused(board, wt_results, tmp_path):
    src = json.loads(wt_results["strict"].read_text())
    for dotted in ("settings.split", "methods.0.counts.TP", "methods.0.metrics.MODA", "gt.sha256",
                   "methods.0.sha256", "mvbench_version"):
        doc = copy.deepcopy(src)
        obj = doc
        *parents, last = dotted.split(".")
        for k in parents:
            obj = obj[int(k)] if k.isdigit() else obj[k]
        del obj[last]
        with pytest.raises(FormatError, match=f"missing field '{dotted}'"):
            add(_write(tmp_path, doc), board)
    assert not (board / "runs").exists() or not list((board / "runs").iterdir())


def test_edited_result_numbers_are_refused(board, wt_results, tmp_path):
    doc = json.loads(wt_results["strict"].read_text())
    doc["methods"][0]["metrics"]["MODA"] += 1.0
    with pytest.raises(FormatError, match="MODA is .* but its counts give"):
        add(_write(tmp_path, doc), board)
    doc = json.loads(wt_results["strict"].read_text())
    doc["methods"][0]["counts"]["FP"] -= 5
    with pytest.raises(FormatError, match="counts do not add up"):
        add(_write(tmp_path, doc), board)


def test_hand_edited_run_file_is_refused(board, wt_results):
    [p] = add(wt_results["strict"], board)
    rec = json.loads(p.read_text())
    rec["result"]["methods"][0]["metrics"]["MODP"] = 99.0      # consistent with counts, but edited
    p.write_text(json.dumps(rec, indent=2))
    with pytest.raises(FormatError, match="hash mismatch"):
        collect(board)
    rec = json.loads(p.read_text())
    rec["result"]["methods"][0]["metrics"]["MODP"] = json.loads(wt_results["strict"].read_text())["methods"][0]["metrics"]["MODP"]
    rec["method"]["name"] = "Renamed by hand"                   # the wrapper is hashed too
    p.write_text(json.dumps(rec, indent=2))
    with pytest.raises(FormatError, match="the run file hashes to"):
        collect(board)
    with pytest.raises(FormatError, match="hash mismatch"):
        add(p, board, force=True)  # re-adding an edited run file is refused as well


def test_changed_prediction_file_is_refused(board, tmp_path):
    pred = tmp_path / "det.txt"
    shutil.copy(need_data("predictions", "mvdet_wildtrack", "test-demo.txt"), pred)
    doc = _eval([pred], root=str(need_data("wildtrack")))
    p = _write(tmp_path, doc)
    with open(pred, "a") as f:
        f.write("1800 100 100\n")
    with pytest.raises(FormatError, match="changed after it was scored"):
        add(p, board)


def test_cli_errors_are_one_line(board, wt_results, tmp_path):
    doc = json.loads(wt_results["strict"].read_text())
    del doc["methods"][0]["counts"]
    bad = _write(tmp_path, doc)
    r = subprocess.run([sys.executable, "-m", "mvbench", "leaderboard", "--board-dir", str(board), "add", str(bad)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "missing field 'methods.0.counts" in lines[0] and str(bad) in lines[0]
    r = subprocess.run([sys.executable, "-m", "mvbench", "leaderboard", "--board-dir", str(board), "add",
                        str(wt_results["strict"]), "--no-render"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "mvbench", "leaderboard", "--board-dir", str(board), "add",
                        str(wt_results["strict"]), "--name", "again", "--no-render"], capture_output=True, text=True)
    assert r.returncode == 2 and "duplicate" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_check_reports_a_stale_rendering(board, wt_results):
    pytest.importorskip("matplotlib")              # render() draws the chart
    from mvbench.leaderboard import check
    render(board, chart=False)
    add(wt_results["strict"], board)
    problems = check(board)
    assert any("README.md: out of date" in p for p in problems)
    render(board)
    assert check(board) == []


def test_result_with_two_methods_adds_two_runs(board, tmp_path):
    root = need_data("wildtrack")
    a = need_data("predictions", "mvdet_wildtrack", "test-demo.txt")
    b = need_data("predictions", "mvrpn_wildtrack", "all_res_f6feb45e.txt")
    doc = _eval([f"mvdet={a}", f"mvrpn={b}@mvrpn"], root=str(root))      # one `mvbench eval` call over two files
    # the same file twice in one result is refused, not added twice
    doc3 = _eval([f"mvrpn={b}@mvrpn", f"copy={b}@mvrpn"], root=str(root))
    with pytest.raises(UsageError, match="are the same predictions"):
        add(_write(tmp_path, doc3, "twice.json"), board)
    assert not (board / "runs").exists() or not list((board / "runs").glob("*.json"))
    p = _write(tmp_path, doc)
    with pytest.raises(UsageError, match="--label names one method"):
        add(p, board, label="x")
    runs = add(p, board)
    assert sorted(load_run(r).record["method"]["result_name"] for r in runs) == ["mvdet", "mvrpn"]


def test_self_hash_of_a_result_is_verified(board, wt_results, tmp_path):
    doc = json.loads(wt_results["strict"].read_text())
    doc["sha256"] = sha256_json(doc)
    [p] = add(_write(tmp_path, doc), board)
    assert load_run(p).result["sha256"] == doc["sha256"]
    doc["methods"][0]["metrics"]["MODP"] += 0.5
    with pytest.raises(FormatError, match="its sha256 field records"):
        add(_write(tmp_path, doc, "edited.json"), board, name="edited")


def test_mode_and_radius_must_be_the_boards(board, wt_results, tmp_path):
    # a board that accepts only the MATLAB devkit's mode refuses a strict run
    cfg = json.loads((board / "boards.json").read_text())
    for b in cfg["boards"]:
        b["modes"] = ["matlab"]
    (board / "boards.json").write_text(json.dumps(cfg))
    with pytest.raises(UsageError, match="mode is 'strict', the board accepts matlab"):
        add(wt_results["strict"], board, board="wildtrack-nomask")
    [p] = add(wt_results["matlab"], board)
    assert load_run(p).settings["compat"] == "matlab"
    doc = _eval([need_data("predictions", "mvdet_wildtrack", "test-demo.txt")], root=str(need_data("wildtrack")),
                compat="matlab", radius=1.0)
    with pytest.raises(UsageError, match="radius is 1.0 m, the board's is 0.5 m"):
        add(_write(tmp_path, doc), board, board="wildtrack-nomask")


def test_run_hash_ignores_formatting_but_not_content(board, wt_results):
    [p] = add(wt_results["strict"], board)
    rec = json.loads(p.read_text())
    p.write_text(json.dumps(dict(reversed(list(rec.items()))), indent=None, separators=(", ", ": ")))
    assert load_run(p).record == rec              # re-indented, keys reordered: still verifies
    rec["result"]["methods"][0]["ci"]["MODA"][0] -= 1e-9
    p.write_text(json.dumps(rec))
    with pytest.raises(FormatError, match="hash mismatch"):
        load_run(p)


# ---- paths: a published run names its files as anyone with the data has them ---------------------
def _repo_with_board(tmp_path) -> tuple[Path, Path]:
    """tmp/repo/leaderboard (the boards, no runs) and tmp/repo/predictions/det.txt (a real file)."""
    repo = tmp_path / "repo"
    d = repo / "leaderboard"
    d.mkdir(parents=True)
    for f in ("boards.json", "published.csv"):
        shutil.copy(LB / f, d)
    pred = repo / "predictions" / "det.txt"
    pred.parent.mkdir()
    shutil.copy(need_data("predictions", "mvdet_wildtrack", "test-demo.txt"), pred)
    return repo, d


def test_a_result_naming_files_only_this_machine_has_is_refused(tmp_path):
    repo, d = _repo_with_board(tmp_path)
    elsewhere = tmp_path / "elsewhere" / "det.txt"
    elsewhere.parent.mkdir()
    shutil.copy(repo / "predictions" / "det.txt", elsewhere)
    p = _write(tmp_path, _eval([elsewhere], root=str(need_data("wildtrack")), bootstrap=0))
    with pytest.raises(UsageError, match="only this machine has: .*elsewhere/det.txt"):
        add(p, d)
    assert not (d / "runs").exists()
    r = subprocess.run([sys.executable, "-m", "mvbench", "leaderboard", "--board-dir", str(d), "add", str(p),
                        "--no-render"], capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "$MVBENCH_DATA" in r.stderr
    doc = _eval([repo / "predictions" / "det.txt"], root=str(need_data("wildtrack")), bootstrap=0)
    doc["methods"][0]["file"] = str(repo / "leaderboard" / ".." / "predictions" / "det.txt")   # '..' climbs
    doc["command"] = "mvbench eval ../predictions/det.txt"
    with pytest.raises(UsageError, match=r"only this machine has: \.\./predictions/det.txt"):
        add(_write(tmp_path, doc, "climb.json"), d)


def test_absolute_paths_inside_the_repository_are_recorded_relative_and_check_rereads_them(tmp_path):
    from mvbench.leaderboard.check import portability_problems, reevaluation_problems
    from mvbench.leaderboard.records import load_runs, record_sha256
    repo, d = _repo_with_board(tmp_path)
    pred = repo / "predictions" / "det.txt"
    doc = _eval([pred], root=str(need_data("wildtrack")), bootstrap=0)
    doc["command"] = f"mvbench eval {pred} --root {need_data('wildtrack')}"
    [run] = add(_write(tmp_path, doc), d)
    text = run.read_text()
    rec = json.loads(text)
    assert rec["result"]["methods"][0]["file"] == "predictions/det.txt"
    # the command is rebuilt from the verified settings (the format read, the resamples), not taken as given
    assert rec["command"] == ("mvbench eval predictions/det.txt@mvdet --dataset wildtrack --root "
                              "$MVBENCH_DATA/wildtrack --bootstrap 0")
    assert str(tmp_path) not in text and rec["result"]["settings"]["root"] == "$MVBENCH_DATA/wildtrack"
    _, entries = collect(d)
    assert portability_problems(load_runs(d / "runs")) == [] and reevaluation_problems(d, entries) == []
    rec["result"]["methods"][0]["file"] = str(pred)        # a run file naming an absolute path
    from mvbench.leaderboard.command import eval_command
    rec["command"] = rec["result"]["command"] = eval_command(rec["result"])
    rec["result_sha256"] = sha256_json(rec["result"])
    rec["sha256"] = record_sha256(rec)
    run.write_text(json.dumps(rec))
    [problem] = portability_problems(load_runs(d / "runs"))
    assert str(run) in problem and str(pred) in problem and "only one machine has" in problem
