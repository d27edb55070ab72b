"""Collection boards (GMVD): `mvbench eval PRED --root COLLECTION` results go on a board of their
own, re-run from their recorded settings, ranked by the mean over sequences with the pooled MODA
beside it; forged figures and results of another kind, split or collection are refused."""
from __future__ import annotations

import copy
import json
import shutil
from itertools import count
from pathlib import Path

import pandas as pd
import pytest

from mvbench.datasets.collection import load_collection
from mvbench.errors import FormatError, UsageError
from mvbench.leaderboard import add, check, collect, render, rendered
from mvbench.leaderboard.records import load_run, record_sha256, sha256_json

from conftest import need_data
from test_collections import SEQ2, TEST_SEQ, build
from test_eval_collections import noisy

REPO = Path(__file__).resolve().parents[1]
LB = REPO / "leaderboard"
BOARD = "gmvd-test"
_n = count()


def _eval(preds, **kw) -> dict:
    from mvbench.evaluation.run import evaluate_files
    kw.setdefault("bootstrap", 50)
    return evaluate_files([str(p) for p in preds], command="mvbench eval (test)", **kw).document()


def _collection_board(doc: dict, **change) -> dict:
    b = {"id": BOARD, "title": "GMVD test (two sequences)", "dataset": "collection", "split": "test",
         "frames": doc["methods"][0]["frames"], "radius_m": 0.5, "modes": ["strict", "pyeval"],
         "mask": None, "mask_modes": [], "description": "A small collection made from test-data copies.",
         "gt_sha256": {doc["gt"]["sha256"]: "the copies' annotations"},
         "collection": {"sequences": 2, "rank": "macro", "split_sha256": {doc["gt"]["split_sha256"]: "test split"}}}
    b.update(change)
    return b


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """repo/coll (a collection: a MultiviewX copy with 2 test frames, a Wildtrack copy with 100),
    repo/predictions/*.csv, the results, and boards.json: the shipped boards and a collection board."""
    repo = tmp_path_factory.mktemp("repo")
    coll = build(repo)
    gt = load_collection(coll).ground_truth("test")
    a = noisy(gt, 1).drop(columns="score")
    rest = a[a["sequence"] == SEQ2].groupby("frame").tail(-1).index     # SEQ2's rows but one per frame
    a = a.drop(rest[: int(len(rest) * 0.7)])            # SEQ2 poorly predicted: the mean differs from pooled
    preds = repo / "predictions"
    preds.mkdir()
    a.to_csv(preds / "A.csv", index=False)
    train = load_collection(coll).sequence(SEQ2).dataset.ground_truth([4]).assign(sequence=SEQ2)
    moved = a[~((a["sequence"] == SEQ2) & (a["frame"] == 6))]            # test frame 6 predicted as train frame 4
    pd.concat([moved, train[["sequence", "frame", "x", "y"]]]).to_csv(preds / "A_train.csv", index=False)
    res = repo / "results"
    res.mkdir()
    docs = {"strict": _eval([preds / "A.csv"], root=str(coll)),
            "pyeval": _eval([preds / "A.csv"], root=str(coll), compat="pyeval"),
            "train-frame": _eval([preds / "A_train.csv"], root=str(coll), compat="pyeval")}
    paths = {}
    for k, doc in docs.items():
        paths[k] = res / f"{k}.json"
        paths[k].write_text(json.dumps(doc, indent=1))
    boards = json.loads((LB / "boards.json").read_text())
    boards["boards"].append(_collection_board(docs["strict"]))
    return {"repo": repo, "coll": coll, "results": paths, "boards": boards, "docs": docs, "pred": a}


def _board_dir(setup, boards: dict | None = None) -> Path:
    """A fresh leaderboard folder inside the repository (where `check` finds the recorded paths)."""
    d = setup["repo"] / f"lb{next(_n)}"
    d.mkdir()
    shutil.copy(LB / "published.csv", d)
    (d / "boards.json").write_text(json.dumps(boards or setup["boards"], indent=1))
    return d


def _write(setup, doc: dict, name: str) -> Path:
    p = setup["repo"] / "results" / name
    p.write_text(json.dumps(doc))
    return p


def _one_line_cli(*args) -> str:
    from clirun import one_line_error
    return one_line_error("leaderboard", *args)


# ---- a result goes on, is checked and is rendered ----------------------------------------------
def test_a_collection_result_goes_on_its_board_ranked_by_the_mean_with_the_pooled_moda_beside(setup):
    d = _board_dir(setup)
    [p] = add(setup["results"]["strict"], d, label="noisy GT")
    run = load_run(p)
    m = setup["docs"]["strict"]["methods"][0]
    seen = len(setup["pred"][["sequence", "frame"]].drop_duplicates())           # the file's (sequence, frame) pairs
    assert run.board == BOARD and run.record["verified"]["frames"] == {"count": seen, "outside_split": 0}
    assert run.result["settings"]["root"] == "coll" and run.result["command"].startswith("mvbench eval ")
    assert "--root coll" in run.result["command"]
    macro, pooled = m["macro"]["MODA"], m["metrics"]["MODA"]
    assert abs(macro - pooled) > 1.0                            # the two figures tell apart
    [e] = [e for e in collect(d)[1] if e.provenance == "computed"]
    assert e.metrics["MODA"] == pytest.approx(macro) and e.beside["MODA"] == pytest.approx(pooled)
    assert e.ci["MODA"] == pytest.approx(tuple(m["macro_ci"]["MODA"]))
    pytest.importorskip("matplotlib")
    render(d)
    text = (d / "README.md").read_text()
    lo, hi = m["macro_ci"]["MODA"]
    plo, phi = m["ci"]["MODA"]
    assert "ranked by the mean over sequences (`macro`), the pooled MODA beside it" in text
    assert "| pooled MODA |" in text
    assert f"| {macro:.1f} ({lo:.1f}–{hi:.1f}) |" in text and f"| {pooled:.1f} ({plo:.1f}–{phi:.1f}) |" in text
    assert f"{SEQ2} {m['sequences'][0]['metrics']['MODA']:.1f}" in text
    page = (d / "index.html").read_text()
    assert ">pooled MODA</th>" in page and f'data-v="{pooled:.6f}"' in page and f'data-v="{macro:.6f}"' in page
    assert (d / "leaderboard.png").stat().st_size > 0
    assert check(d) == []
    only = rendered(d, datasets=["collection"], chart=False)["README.md"].decode()    # --dataset collection
    assert "## GMVD test (two sequences)" in only and "## Wildtrack*" not in only


def test_pyeval_runs_go_on_too_and_check_re_runs_them(setup):
    d = _board_dir(setup)
    [p] = add(setup["results"]["pyeval"], d, label="noisy GT")
    assert load_run(p).settings["compat"] == "pyeval" and "--compat pyeval" in load_run(p).record["command"]
    pytest.importorskip("matplotlib")
    render(d)
    assert check(d) == []


def test_a_result_on_another_collection_is_refused_even_claiming_the_boards_hashes(setup):
    """A copy of the collection with one person fewer in one annotation file: another gt.sha256."""
    other = setup["repo"] / "coll-other"
    if not other.exists():
        shutil.copytree(setup["coll"], other)
        f = other / TEST_SEQ / "annotations_positions" / "00000000.json"
        f.write_text(json.dumps(json.loads(f.read_text())[:-1]))
    doc = _eval([setup["repo"] / "predictions" / "A.csv"], root=str(other))
    assert doc["gt"]["sha256"] != setup["docs"]["strict"]["gt"]["sha256"]
    d = _board_dir(setup)
    with pytest.raises(UsageError, match=r"fits no board; closest 'gmvd-test': ground truth sha256 .* is not one "
                                         r"the board accepts"):
        add(_write(setup, doc, "other.json"), d)
    doc["gt"]["sha256"] = setup["docs"]["strict"]["gt"]["sha256"]     # the board's hash, claimed
    with pytest.raises(FormatError, match=r"gt.sha256 is .* but re-evaluation gives"):
        add(_write(setup, doc, "other-claimed.json"), d)
    boards = copy.deepcopy(setup["boards"])
    boards["boards"][-1]["collection"]["split_sha256"] = {"1" * 64: "another split"}
    with pytest.raises(UsageError, match=r"closest 'gmvd-test': split sha256 .* is not one the board accepts"):
        add(setup["results"]["strict"], _board_dir(setup, boards))
    assert not (d / "runs").exists()


# ---- forged figures ----------------------------------------------------------------------------
def test_a_forged_macro_is_refused_before_anything_runs(setup):
    d = _board_dir(setup)
    doc = copy.deepcopy(setup["docs"]["strict"])
    doc["methods"][0]["macro"]["MODA"] += 3.0
    p = _write(setup, doc, "macro.json")
    with pytest.raises(FormatError, match=r"macro.MODA is .* but the mean of its sequences gives"):
        add(p, d)
    assert "macro.MODA is" in _one_line_cli("--board-dir", d, "add", p, "--no-render")


def _forge_sequence(doc: dict) -> dict:
    """One sequence's counts edited consistently (TP + 1, FN - 1), its metrics, the pooled counts and
    metrics and the macro recomputed: every self-consistency check passes."""
    m = doc["methods"][0]
    q = m["sequences"][0]
    for c in (q["counts"], m["counts"]):
        c["TP"] += 1
        c["FN"] -= 1
        c["N_pred"] += 1
        c["FP"] += 0
    for target in (q, m):
        c = target["counts"]
        target["metrics"]["MODA"] = 100.0 * (1 - (c["FP"] + c["FN"]) / c["N_gt"])
        target["metrics"]["precision"] = 100.0 * c["TP"] / (c["TP"] + c["FP"])
        target["metrics"]["recall"] = 100.0 * c["TP"] / c["N_gt"]
    for k in m["macro"]:
        vals = [s["metrics"][k] for s in m["sequences"]]
        m["macro"][k] = sum(vals) / len(vals)
    return doc


def test_a_consistently_forged_sequence_entry_is_refused_by_the_re_evaluation(setup):
    d = _board_dir(setup)
    p = _write(setup, _forge_sequence(copy.deepcopy(setup["docs"]["strict"])), "seq.json")
    with pytest.raises(FormatError, match=r"counts.TP is .* but re-evaluation gives"):
        add(p, d)
    doc = copy.deepcopy(setup["docs"]["strict"])
    doc["methods"][0]["macro_ci"]["MODA"] = [0.0, 100.0]                 # a widened CI of the mean alone
    with pytest.raises(FormatError, match=r"macro_ci.MODA.0 is 0.0 but re-evaluation gives"):
        add(_write(setup, doc, "macro-ci.json"), d)
    doc = copy.deepcopy(setup["docs"]["strict"])
    doc["methods"][0]["sequences"][0]["sequence"] = "DATASETS/scene9/config1/seq1"
    with pytest.raises(FormatError, match=r"sequences.0.sequence is .* but re-evaluation gives"):
        add(_write(setup, doc, "name.json"), d)
    assert not (d / "runs").exists()


@pytest.mark.parametrize("edit, message", [
    (lambda m: m["sequences"].pop(), "1 sequence entries, but gt.sequences is 2"),
    (lambda m: m["sequences"][1]["counts"].update({k: m["sequences"][1]["counts"][k] + d
                                                   for k, d in (("TP", -1), ("FN", 1), ("N_pred", -1))}),
     "sequence DATASETS/scene5/config1/seq1: MODA is"),
    (lambda m: m["sequences"][0].update(frames=m["sequences"][0]["frames"] + 1), "the sequences' frames sum to"),
    (lambda m: m.pop("macro"), "missing field 'methods.0.macro'"),
    (lambda m: m["macro"].update(MODA="85"), "should be a finite number or null"),
])
def test_inconsistent_collection_figures_are_one_line_errors(setup, edit, message):
    d = _board_dir(setup)
    doc = copy.deepcopy(setup["docs"]["strict"])
    edit(doc["methods"][0])
    p = _write(setup, doc, "bad.json")
    with pytest.raises(FormatError, match=message):
        add(p, d)
    assert message in _one_line_cli("--board-dir", d, "add", p, "--no-render")


def test_check_reports_a_rehashed_run_with_a_forged_sequence(setup):
    d = _board_dir(setup)
    [p] = add(setup["results"]["strict"], d)
    rec = json.loads(p.read_text())
    rec["result"] = _forge_sequence(rec["result"])
    rec["result_sha256"] = sha256_json(rec["result"])
    rec["sha256"] = record_sha256(rec)
    p.write_text(json.dumps(rec, indent=1))
    render(d, chart=False)
    problems = check(d)
    assert any(str(p) in x and "counts.TP is" in x and "re-evaluation gives" in x for x in problems), problems


# ---- results of the other kind, split, frames --------------------------------------------------
def test_a_collection_result_never_fits_a_one_dataset_board_nor_the_other_way(setup):
    d = _board_dir(setup)
    with pytest.raises(UsageError, match="a collection result \\(2 sequences.*board 'wildtrack-nomask' scores one dataset"):
        add(setup["results"]["strict"], d, board="wildtrack-nomask")
    pred = need_data("predictions", "mvdet_wildtrack", "test-demo.txt")
    local = setup["repo"] / "predictions" / "test-demo.txt"
    if not local.exists():
        shutil.copy(pred, local)
    one = _write(setup, _eval([local], root=str(need_data("wildtrack")), bootstrap=0), "one.json")
    with pytest.raises(UsageError, match="scored on one dataset .*board 'gmvd-test' scores a collection of 2 sequences"):
        add(one, d, board=BOARD)
    line = _one_line_cli("--board-dir", d, "add", setup["results"]["strict"], "--board", "multiviewx", "--no-render")
    assert "a collection result" in line
    [p] = add(one, d)                               # it still goes on its own board
    assert load_run(p).board == "wildtrack-nomask"


def test_pyeval_predictions_on_a_train_frame_of_a_test_sequence_are_refused(setup):
    """pyeval scores the frames a file predicts: SEQ2's train frame 4 would be scored as if a test frame."""
    d = _board_dir(setup)
    doc = setup["docs"]["train-frame"]
    assert doc["methods"][0]["frames"] == setup["docs"]["pyeval"]["methods"][0]["frames"]   # as many frames
    with pytest.raises(UsageError, match=r"does not fit board 'gmvd-test': 1 predicted frame\(s\) are not among "
                                         r"their sequences' test frames$"):
        add(setup["results"]["train-frame"], d, board=BOARD)


def test_another_split_or_number_of_sequences_does_not_fit(setup):
    d = _board_dir(setup)
    doc = _eval([setup["repo"] / "predictions" / "A.csv"], root=str(setup["coll"]), split="all", bootstrap=0,
                allow_extra_frames=True)
    with pytest.raises(UsageError, match=r"closest 'gmvd-test': split is 'all', the board's is 'test'"):
        add(_write(setup, doc, "all.json"), d)
    boards = copy.deepcopy(setup["boards"])
    boards["boards"][-1]["collection"]["sequences"] = 3
    with pytest.raises(UsageError, match="2 sequences scored, the board's split has 3"):
        add(setup["results"]["strict"], _board_dir(setup, boards))


# ---- boards.json ---------------------------------------------------------------------------------
@pytest.mark.parametrize("change, message", [
    ({"collection": None}, "dataset 'collection' needs a 'collection' object"),
    ({"dataset": "wildtrack"}, "a 'collection' object needs dataset 'collection'"),
    ({"gt_sha256": {}}, "a collection board pins its ground truth"),
    ({"collection": {"sequences": 2, "rank": "median", "split_sha256": {"a": ""}}}, "collection.rank should be one of"),
    ({"collection": {"sequences": 0, "split_sha256": {"a": ""}}}, "collection.sequences should be a count"),
    ({"collection": {"sequences": 2}}, "collection.split_sha256 should name"),
    ({"frame_range": [0, 10]}, "a collection board has no mask and no frame_range"),
])
def test_a_bad_collection_board_is_a_one_line_error(setup, change, message):
    boards = copy.deepcopy(setup["boards"])
    board = boards["boards"][-1]
    board.update(change)
    if board.get("collection") is None:
        del board["collection"]
    d = _board_dir(setup, boards)
    with pytest.raises(FormatError, match=message):
        collect(d)
    assert message in _one_line_cli("--board-dir", d, "--no-chart", "--force")
