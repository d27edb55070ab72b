"""Everything a leaderboard run shows is re-computed or rebuilt from verified fields.

One test per class of hole an adversarial submitter found: shown fields the re-evaluation does
not give (threshold protocol, oracle, curve, version, evaluator notes), a forged command line,
settings of the wrong type or value, an edited quoted number or an unrelated chart, a prediction
file that is a link out of the repository, and free text that splits a README row or carries HTML.
"""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from mvbench.errors import FormatError, MvbenchError, UsageError
from mvbench.leaderboard import add, check, collect, render
from mvbench.leaderboard.records import record_sha256, sha256_json

from conftest import need_data
from test_leaderboard_add import _eval, _repo_with_board, _write

REPO = Path(__file__).resolve().parents[1]
LB = REPO / "leaderboard"


@pytest.fixture(scope="module")
def result(tmp_path_factory) -> Path:
    """A real strict result (MVDet's released Wildtrack predictions, 50 resamples), data under $MVBENCH_DATA."""
    doc = _eval([need_data("predictions", "mvdet_wildtrack", "test-demo.txt")], dataset="wildtrack", bootstrap=50)
    p = tmp_path_factory.mktemp("results") / "strict.json"
    p.write_text(json.dumps(doc, indent=1))
    return p


def _doc(p: Path) -> dict:
    return json.loads(p.read_text())


def _runs(board: Path) -> list[Path]:
    return sorted((board / "runs").glob("*.json")) if (board / "runs").exists() else []


def _rewrite(p: Path, edit) -> None:
    """Edit a run file and recompute both hashes (what someone who knows the format does)."""
    rec = json.loads(p.read_text())
    edit(rec)
    rec["result_sha256"] = sha256_json(rec["result"])
    rec["sha256"] = record_sha256(rec)
    p.write_text(json.dumps(rec, indent=1))


def _one_line_cli(*args) -> str:
    from clirun import one_line_error
    return one_line_error("leaderboard", *args)


# ---- shown fields must be what the re-evaluation gives ------------------------------------------
SHOWN_EDITS = {
    "threshold protocol": lambda d: d["settings"].update(threshold_protocol="validation"),
    "oracle": lambda d: d["methods"][0].update(oracle={"threshold": 0.4, "MODA": 97.0}),
    "curve": lambda d: d["methods"][0].update(curve={"threshold": [0.4], "MODA": [97.0]}),
    "at_threshold": lambda d: d["methods"][0].update(at_threshold={"MODA": 97.0}),
    "version": lambda d: d.update(mvbench_version="9.9.9"),
    "evaluator notes": lambda d: d["methods"][0].update(notes=["scored by the MATLAB devkit itself"]),
    "comparisons": lambda d: d.update(comparisons=[{"a": "x", "b": "y", "p": 0.01}]),
}


@pytest.mark.parametrize("edit", SHOWN_EDITS)
def test_a_shown_field_the_reevaluation_does_not_give_is_refused(board, result, tmp_path, edit):
    doc = _doc(result)
    SHOWN_EDITS[edit](doc)
    with pytest.raises(FormatError, match="but re-evaluation gives"):
        add(_write(tmp_path, doc), board)
    assert not _runs(board)


def test_check_reports_a_shown_field_edited_behind_recomputed_hashes(board, result):
    [p] = add(result, board)
    _rewrite(p, lambda rec: rec["result"]["settings"].update(threshold_protocol="validation"))
    [line] = [x for x in check(board) if str(p) in x]
    assert "settings.threshold_protocol is 'validation' but re-evaluation gives null" in line


# ---- the command line is rebuilt from the verified settings --------------------------------------
def test_the_command_shown_is_rebuilt_from_the_verified_settings(board, result, tmp_path):
    from mvbench.leaderboard.command import eval_command
    doc = _doc(result)
    doc["command"] = "mvbench eval secret.txt --compat matlab --radius 2"
    [p] = add(_write(tmp_path, doc), board)
    rec = json.loads(p.read_text())
    assert rec["command"] == rec["result"]["command"] == eval_command(rec["result"])
    assert rec["command"] == ("mvbench eval $MVBENCH_DATA/predictions/mvdet_wildtrack/test-demo.txt@mvdet "
                              "--dataset wildtrack --bootstrap 50")        # the format read, the resamples
    render(board, chart=False)
    assert "secret" not in (board / "README.md").read_text() and rec["command"] in (board / "README.md").read_text()
    _rewrite(p, lambda r: (r.update(command="mvbench eval other.txt"), r["result"].update(command="mvbench eval other.txt")))
    with pytest.raises(FormatError, match="is not the command line of the run's settings"):
        collect(board)
    assert "not the command line" in _one_line_cli("--board-dir", board, "check")


# ---- settings of the wrong type or value ---------------------------------------------------------
BAD_SETTINGS = [("seed", "0"), ("seed", -1), ("seed", 1.5), ("ci", 150), ("ci", "95"), ("bootstrap", -5),
                ("bootstrap", "many"), ("block", 0), ("block", [1]), ("origin", 5), ("origin", ["a", "b"]),
                ("format", 3), ("sweep", 0.5), ("sweep", ["x"]), ("threshold_from", ["val.txt"]),
                ("threshold_from", {"a": 1}), ("mask_mode", "inside"), ("check", "yes"), ("radius", "0.5"), ("format", "zzz"),
                ("bootstrap", 10 ** 7), ("mask_grid", "mvchm-wildtrack")]


@pytest.mark.parametrize("key,value", BAD_SETTINGS)
def test_a_setting_of_the_wrong_type_or_value_is_a_one_line_error(board, result, tmp_path, key, value):
    doc = _doc(result)
    doc["settings"][key] = value
    with pytest.raises(MvbenchError) as e:
        add(_write(tmp_path, doc), board)
    assert f"settings.{key}" in str(e.value) and "\n" not in str(e.value)
    assert not _runs(board)


def test_the_cli_refuses_a_bad_setting_in_one_line(board, result, tmp_path):
    doc = _doc(result)
    doc["settings"]["origin"] = 5
    assert "settings.origin" in _one_line_cli("--board-dir", board, "add", _write(tmp_path, doc), "--no-render")


# ---- quoted rows and rendered files are checked against their sources ---------------------------
def test_an_edited_quoted_number_is_refused_even_when_re_rendered(board):
    csv = board / "published.csv"
    text = csv.read_text(encoding="utf-8")
    assert ",95.3," in text
    csv.write_text(text.replace(",95.3,", ",97.3,", 1), encoding="utf-8")
    with pytest.raises(FormatError, match="boards.json pins"):
        collect(board)
    with pytest.raises(FormatError, match="boards.json pins"):
        render(board, chart=False)


def test_a_quoted_tracking_row_added_without_its_pin_is_refused(tmp_path):
    from mvbench.leaderboard.tracking import collect_tracking
    d, _ = _track_board(tmp_path)
    cfg = json.loads((d / "tracking-boards.json").read_text())
    cfg["boards"][0]["quoted"].append({"method": "Forged tracker", "metrics": {"HOTA": 99.0}, "source": "none"})
    (d / "tracking-boards.json").write_text(json.dumps(cfg))
    with pytest.raises(FormatError, match="quoted_sha256 records"):
        collect_tracking(d)


def test_every_quoted_row_names_its_source(board):
    import hashlib
    csv = board / "published.csv"
    lines = csv.read_text(encoding="utf-8").splitlines(True)
    lines[1] = lines[1].replace('"MvCHM paper (arXiv:2207.02013), Table 1"', '""', 1)
    csv.write_text("".join(lines), encoding="utf-8")
    cfg = json.loads((board / "boards.json").read_text())
    cfg["published_sha256"] = hashlib.sha256(csv.read_bytes()).hexdigest()     # even with the pin updated
    (board / "boards.json").write_text(json.dumps(cfg))
    with pytest.raises(FormatError, match="has no source"):
        collect(board)


def test_an_unrelated_chart_carrying_the_data_hash_is_reported(board):
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    from mvbench.leaderboard.chart import HASH_KEY, png_text
    render(board)
    assert check(board) == []
    png = board / "leaderboard.png"
    h = png_text(png.read_bytes())[HASH_KEY]
    fig = Figure(figsize=(4, 3))
    fig.add_subplot(1, 1, 1).text(0.5, 0.5, "all methods: 100 MODA")
    fig.savefig(png, format="png", metadata={HASH_KEY: h})
    assert png_text(png.read_bytes())[HASH_KEY] == h
    [line] = check(board)
    assert str(png) in line and "is not a drawing of the current data" in line


# ---- a link out of the repository names a file only this machine has ----------------------------
def test_a_link_inside_the_repository_to_a_file_elsewhere_is_refused(tmp_path):
    repo, d = _repo_with_board(tmp_path)
    elsewhere = tmp_path / "elsewhere" / "det.txt"
    elsewhere.parent.mkdir()
    shutil.copy(repo / "predictions" / "det.txt", elsewhere)
    link = repo / "predictions" / "link.txt"
    link.symlink_to(elsewhere)
    doc = _eval([link], dataset="wildtrack", bootstrap=0)
    with pytest.raises(UsageError, match=r"only this machine has: predictions/link.txt \(a link to .*elsewhere/det.txt\)"):
        add(_write(tmp_path, doc), d)
    assert not (d / "runs").exists()
    inner = repo / "predictions" / "inner.txt"                  # a link within the repository is fine
    inner.symlink_to(repo / "predictions" / "det.txt")
    [run] = add(_write(tmp_path, _eval([inner], dataset="wildtrack", bootstrap=0)), d)
    from mvbench.leaderboard.check import portability_problems
    from mvbench.leaderboard.records import load_runs
    assert portability_problems(load_runs(d / "runs"), repo) == []
    inner.unlink()
    inner.symlink_to(elsewhere)                                  # check reports a link that now leads out
    [problem] = portability_problems(load_runs(d / "runs"), repo)
    assert "a link to" in problem and str(run) in problem


# ---- free text is one line and escaped -----------------------------------------------------------
@pytest.mark.parametrize("flag", ["label", "note", "citation", "inputs"])
def test_free_text_with_a_line_break_is_refused(board, result, flag):
    with pytest.raises(FormatError, match="free text is one line"):
        add(result, board, **{flag: "first line\nMODA 99.9 | 99.9"})
    assert not _runs(board)


def test_markup_in_free_text_is_escaped_and_keeps_the_row_whole(board, result):
    add(result, board, label="<script>alert(1)</script> | *MVDet*", note="<b>best</b> | [x](http://e.x)")
    render(board, chart=False)
    text = (board / "README.md").read_text()
    assert "<script>" not in text and "<b>" not in text and "[x](http://e.x)" not in text
    [row] = [ln for ln in text.splitlines() if ln.startswith("| ") and "alert" in ln]
    assert len(re.findall(r"(?<!\\)\|", row)) == 12                # 11 columns, none split
    assert row.split(" | ")[6] == "computed"                         # MODA..recall stay in their columns
    html = (board / "index.html").read_text()
    assert "<script>alert" not in html and "&lt;script&gt;alert(1)&lt;/script&gt;" in html


def test_a_run_file_whose_free_text_has_a_line_break_is_refused(board, result):
    [p] = add(result, board)
    _rewrite(p, lambda rec: rec["method"].update(note="ok\n| 1 | forged | 99.9 |"))
    with pytest.raises(FormatError, match="one line"):
        collect(board)


# ---- the tracking leaderboard has the same rules -------------------------------------------------
def _track_board(tmp_path) -> tuple[Path, Path]:
    d = tmp_path / "lb"
    (d / "tracking-runs").mkdir(parents=True)
    for f in ("boards.json", "published.csv", "tracking-boards.json"):
        shutil.copy(LB / f, d)
    run = sorted((LB / "tracking-runs").glob("*.json"))[0]
    shutil.copy(run, d / "tracking-runs" / run.name)
    return d, d / "tracking-runs" / run.name


TRACK_EDITS = {
    "command": (lambda r: (r.update(command="mvbench eval --track x"), r["result"].update(command="mvbench eval --track x")),
                "not the command line"),
    "label": (lambda r: r["method"].update(name="a\nb"), "one line"),
    "setting": (lambda r: r["result"]["settings"].update(seed="0"), "settings.seed"),
}


@pytest.mark.parametrize("edit", TRACK_EDITS)
def test_tracking_runs_are_held_to_the_same_rules(tmp_path, edit):
    from mvbench.leaderboard.tracking import collect_tracking
    d, p = _track_board(tmp_path)
    collect_tracking(d)
    how, message = TRACK_EDITS[edit]
    _rewrite(p, how)
    with pytest.raises(FormatError, match=message):
        collect_tracking(d)


def test_a_tracking_run_whose_version_was_edited_is_reported(tmp_path, data_env):
    from mvbench.leaderboard.tracking import track_problems
    d, p = _track_board(tmp_path)
    _rewrite(p, lambda r: r["result"].update(mvbench_version="9.9.9"))
    [line] = track_problems(d)
    assert "mvbench_version is '9.9.9' but re-evaluation gives" in line
