"""Tracking boards: runs re-evaluated through the tracking scorer, edits caught, board fit, the
recorded paths ($MVBENCH_DATA, never ../shared) and the rendering."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from mvbench.errors import FormatError, UsageError
from mvbench.leaderboard.records import record_sha256, sha256_json
from mvbench.leaderboard.tracking import (BOARDS_FILE, RUNS_DIR, board_mismatches, collect_tracking, load_track_boards,
                                          load_track_run, render_track_markdown, track_problems)
from mvbench.datasets.datapaths import expand_data_path as expand

LB = Path(__file__).resolve().parents[1] / "leaderboard"
MVDET_RUN = LB / RUNS_DIR / "mvdet-demo-wildtrack-tracking.json"


def _copy_board(tmp_path, edit=None) -> Path:
    d = tmp_path / "leaderboard"
    (d / RUNS_DIR).mkdir(parents=True)
    (d / "predictions").mkdir()
    shutil.copy(LB / BOARDS_FILE, d / BOARDS_FILE)
    rec = json.loads(MVDET_RUN.read_text())
    shutil.copy(LB / "predictions" / Path(rec["result"]["methods"][0]["file"]).name, d / "predictions")
    for m in rec["result"]["methods"]:          # the run's file, relative to the repository root
        m["file"] = "leaderboard/predictions/" + Path(m["file"]).name
    if edit:
        edit(rec["result"])
    rec["result_sha256"] = sha256_json(rec["result"])
    rec["sha256"] = record_sha256(rec)
    (d / RUNS_DIR / MVDET_RUN.name).write_text(json.dumps(rec))
    return d


def test_tracking_runs_are_reevaluated_through_the_tracking_scorer(tmp_path, wildtrack_root):
    assert track_problems(_copy_board(tmp_path)) == []


def test_an_edited_tracking_ci_is_caught_by_reevaluation(tmp_path, wildtrack_root):
    def edit(result):
        result["methods"][0]["ci"]["HOTA"][0] += 0.5
    problems = track_problems(_copy_board(tmp_path, edit))
    assert len(problems) == 1 and "ci.HOTA.0" in problems[0] and "re-evaluation gives" in problems[0]


def test_an_edited_tracking_metric_is_refused_on_load(tmp_path):
    def edit(result):
        result["methods"][0]["metrics"]["MOTA"] = 95.0
    d = _copy_board(tmp_path, edit)
    with pytest.raises(FormatError, match="MOTA is 95.0 but its counts give"):
        load_track_run(d / RUNS_DIR / MVDET_RUN.name)


@pytest.mark.parametrize("field,value", [("note", "edited"), ("inputs", "GT boxes + noise")])
def test_a_hand_edited_tracking_run_file_is_refused(tmp_path, field, value):
    """The note and the inputs are part of the hashed run."""
    d = _copy_board(tmp_path)
    p = d / RUNS_DIR / MVDET_RUN.name
    rec = json.loads(p.read_text())
    rec["method"][field] = value
    p.write_text(json.dumps(rec))
    with pytest.raises(FormatError, match="hash mismatch"):
        load_track_run(p)


def test_tracking_board_fit_names_each_mismatch():
    board = next(b for b in load_track_boards(LB) if b["id"] == "wildtrack-tracking")
    rec = json.loads(MVDET_RUN.read_text())
    res, m = rec["result"], rec["result"]["methods"][0]
    assert board_mismatches(board, res, m) == []
    res["settings"].update(radius=0.5, split="train")
    why = board_mismatches(board, res, {**m, "frames": 10})
    assert any("radius is 0.5" in w for w in why) and any("split is 'train'" in w for w in why)
    assert any("10 frames scored" in w for w in why)


def test_recorded_tracking_paths_use_mvbench_data_never_shared():
    boards, runs = collect_tracking(LB)
    assert runs
    for r in runs:
        text = json.dumps(r.record)
        assert "../shared" not in text and "/work/" not in text
        assert r.record["result"]["settings"]["root"] == "$MVBENCH_DATA/wildtrack"


def test_expand_needs_the_data_variable(monkeypatch):
    monkeypatch.delenv("MVBENCH_DATA", raising=False)
    monkeypatch.delenv("MVBENCH_TEST_DATA", raising=False)
    assert expand("leaderboard/x.csv") == "leaderboard/x.csv"
    with pytest.raises(UsageError, match="MVBENCH_DATA"):
        expand("$MVBENCH_DATA/wildtrack")
    monkeypatch.setenv("MVBENCH_DATA", "/data")
    assert expand("$MVBENCH_DATA/wildtrack") == "/data/wildtrack" == expand("${MVBENCH_DATA}/wildtrack")


def test_tracking_boards_render_below_detection_in_the_committed_readme():
    boards, runs = collect_tracking(LB)
    lines = render_track_markdown(boards, runs)
    assert lines[0] == "# Tracking"
    readme = (LB / "README.md").read_text()
    assert readme.endswith("\n".join(lines) + "\n")
    assert "MultiviewX tracking" in readme and "No entries yet." in readme


# ---------------------------------------------------------------------------------------------
# inputs: what the tracked detections were made from; runs fed ground truth ranked apart
# (the detection boards' rule, with the same helpers: mvbench.leaderboard.rows)
# ---------------------------------------------------------------------------------------------
def _tracking_board_text(text: str, title: str) -> str:
    tracking = text[text.index("\n# Tracking\n"):]
    start = tracking.index(f"\n## {title}\n")
    nxt = tracking.find("\n## ", start + 1)
    return tracking[start: nxt if nxt > 0 else len(tracking)]


def _rows_of(table_text: str) -> list[list[str]]:
    return [[c.strip() for c in l.strip().strip("|").split("|")] for l in table_text.splitlines()
            if l.startswith("| ") and not l.startswith("| #")]


def test_every_shipped_tracking_run_states_its_inputs():
    paths = sorted((LB / RUNS_DIR).glob("*.json"))
    assert len(paths) == 4
    for p in paths:
        rec = json.loads(p.read_text())
        want = "GT boxes + noise" if rec["name"].startswith("mvbench-mvchm-baseline") else "images"
        assert rec["method"]["inputs"] == want, p.name
    assert load_track_run(paths[0]).record["method"]["inputs"]      # the hashes still verify


def test_tracking_inputs_must_be_text(tmp_path):
    d = _copy_board(tmp_path)
    p = d / RUNS_DIR / MVDET_RUN.name
    rec = json.loads(p.read_text())
    rec["method"]["inputs"] = 3
    rec["sha256"] = record_sha256(rec)
    p.write_text(json.dumps(rec))
    with pytest.raises(FormatError, match="method.inputs"):
        load_track_run(p)


def test_tracking_runs_fed_ground_truth_are_ranked_in_their_own_section():
    from mvbench.leaderboard.rows import ORACLE_TEXT, oracle_title
    readme = (LB / "README.md").read_text(encoding="utf-8")
    wt = _tracking_board_text(readme, "Wildtrack tracking")
    main, _, oracle = wt.partition(f"### {oracle_title('Wildtrack tracking')}\n")
    assert oracle, "no ground-truth section on the Wildtrack tracking board"
    assert oracle.lstrip().startswith(ORACLE_TEXT)
    main_rows, oracle_rows = _rows_of(main), _rows_of(oracle.split("Computed runs:")[0])
    header = next(l for l in main.splitlines() if l.startswith("| # |"))
    col = [c.strip() for c in header.strip().strip("|").split("|")].index("inputs")
    assert [r[0] for r in main_rows] == ["1", "2"] and all(r[col] == "images" for r in main_rows)
    assert main_rows[0][1].startswith("MVDet test-demo.txt") and main_rows[1][1].startswith("MvCHM all_res.txt")
    assert [r[0] for r in oracle_rows] == ["1", "2"] and all(r[col] == "GT boxes + noise" for r in oracle_rows)
    assert all(r[1].startswith("mvbench MvCHM baseline") for r in oracle_rows)
    page = (LB / "index.html").read_text(encoding="utf-8")
    track_page = page[page.index("<h1>Tracking</h1>"):]
    assert 'id="table-wildtrack-tracking-gt-inputs"' in track_page and '<th data-key="inputs"' in track_page
    assert f">{oracle_title('Wildtrack tracking')}</h3>" in track_page


def test_a_tracking_run_without_inputs_is_not_stated_and_ranked_with_the_others(tmp_path):
    d = _copy_board(tmp_path)
    p = d / RUNS_DIR / MVDET_RUN.name
    rec = json.loads(p.read_text())
    del rec["method"]["inputs"]
    rec["sha256"] = record_sha256(rec)
    p.write_text(json.dumps(rec))
    lines = render_track_markdown(*collect_tracking(d))
    assert "| not stated |" in "\n".join(lines) and not any(l.endswith(": runs fed ground truth") for l in lines)


def test_leaderboard_add_records_tracking_inputs(tmp_path, data_env):
    from mvbench.leaderboard.add import leaderboard_add
    d = _copy_board(tmp_path)
    for f in ("boards.json", "published.csv"):
        shutil.copy(LB / f, d / f)
    rec = json.loads((d / RUNS_DIR / MVDET_RUN.name).read_text())
    (d / RUNS_DIR / MVDET_RUN.name).unlink()
    src = tmp_path / "result.json"
    src.write_text(json.dumps(rec["result"]))
    added, rendered = leaderboard_add(src, board_dir=d, name="oracle-test-wildtrack-tracking", label="oracle test",
                                      inputs=" GT boxes + noise ", no_render=True)
    assert rendered == [] and json.loads(added[0].read_text())["method"]["inputs"] == "GT boxes + noise"
    text = "\n".join(render_track_markdown(*collect_tracking(d)))
    assert "### Wildtrack tracking: runs fed ground truth" in text
    assert text.index("runs fed ground truth") < text.index("| 1 | oracle test |")


def test_leaderboard_add_records_tracking_paths_as_a_user_has_them(tmp_path, wildtrack_root):
    """A tracking result scored with absolute paths is recorded with $MVBENCH_DATA/... and paths
    relative to the folder that holds the leaderboard; one naming a file elsewhere is refused."""
    from mvbench.leaderboard.add import add
    from mvbench.tracking.eval_files import evaluate_tracks
    d = _copy_board(tmp_path)
    for f in ("boards.json", "published.csv"):
        shutil.copy(LB / f, d / f)
    (d / RUNS_DIR / MVDET_RUN.name).unlink()
    track = d / "predictions" / Path(json.loads(MVDET_RUN.read_text())["result"]["methods"][0]["file"]).name
    doc = evaluate_tracks([f"mvdet={track}"], root=str(wildtrack_root), bootstrap=50,
                          command=f"mvbench eval --track {track}").document()
    src = tmp_path / "result.json"
    src.write_text(json.dumps(doc))
    [run] = add(src, d, name="mvdet-abs-wildtrack-tracking", force=True)
    rec = json.loads(run.read_text())
    assert rec["result"]["methods"][0]["file"] == f"leaderboard/predictions/{track.name}"
    assert rec["result"]["settings"]["root"] == "$MVBENCH_DATA/wildtrack" and str(tmp_path) not in run.read_text()
    assert track_problems(d) == []
    other = tmp_path.parent / f"{tmp_path.name}-elsewhere.csv"
    shutil.copy(track, other)
    try:
        doc = evaluate_tracks([f"mvdet={other}"], root=str(wildtrack_root), bootstrap=0).document()
        src.write_text(json.dumps(doc))
        with pytest.raises(UsageError, match="only this machine has"):
            add(src, d, name="mvdet-elsewhere-wildtrack-tracking")
    finally:
        other.unlink()


def test_the_document_mvbench_eval_track_json_writes_goes_on_the_leaderboard(tmp_path, wildtrack_root):
    """`mvbench eval --track --json R.json` then `mvbench leaderboard add R.json`: the CLI's
    document carries the GT tracks' sha256, fits the tracking board, and the leaderboard's
    re-evaluation gives exactly its numbers; a --compat motmetrics document fits no board."""
    import subprocess
    import sys
    from mvbench.leaderboard.add import add
    from mvbench.leaderboard.tracking import reevaluate_track
    from mvbench.tracking.eval_files import evaluate_tracks
    d = _copy_board(tmp_path)
    for f in ("boards.json", "published.csv"):
        shutil.copy(LB / f, d / f)
    (d / RUNS_DIR / MVDET_RUN.name).unlink()
    track = d / "predictions" / Path(json.loads(MVDET_RUN.read_text())["result"]["methods"][0]["file"]).name
    out = tmp_path / "r.json"
    r = subprocess.run([sys.executable, "-m", "mvbench", "eval", "--track", f"mine={track}", "--root",
                        str(wildtrack_root), "--bootstrap", "100", "--json", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    ref = reevaluate_track(doc, out, [tmp_path])
    assert doc["gt"]["sha256"] == ref["gt"]["sha256"] and doc["methods"][0]["ci"] == ref["methods"][0]["ci"]
    assert {k: v for k, v in doc.items() if k != "command"} == {k: v for k, v in ref.items() if k != "command"}
    [run] = add(out, d, inputs="images")
    assert json.loads(run.read_text())["board"] == "wildtrack-tracking" and track_problems(d) == []
    mot = evaluate_tracks([f"mine={track}"], root=str(wildtrack_root), compat="motmetrics", bootstrap=0).document()
    p = tmp_path / "mot.json"
    p.write_text(json.dumps(mot))
    with pytest.raises(UsageError, match="compat mode is 'motmetrics'"):
        add(p, d, name="mine-mot-wildtrack-tracking")
