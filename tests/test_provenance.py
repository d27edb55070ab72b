"""Nothing shipped points outside the repository, and the leaderboard's rows say what each
method was given and merge modes that agree."""
from __future__ import annotations

import json
import re
import shlex
import subprocess
from pathlib import Path

import pytest

from conftest import REPO, need_data
from mvbench.errors import UsageError

LB = REPO / "leaderboard"
#: what a clone does not have: the test-data default and folders of the machine that made a file
FORBIDDEN = ("../shared", "/tmp/", "/work/", "/home/")
#: may name the test-data default: the tests, the tools, CI, and README's test paragraph
EXEMPT_DIRS = ("tests/", "tools/", ".ci/")


def _shipped_files() -> list[str]:
    try:
        out = subprocess.run(["git", "-C", str(REPO), "ls-files", "-z"], capture_output=True, check=True)
        files = [f for f in out.stdout.decode().split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        files = [p.relative_to(REPO).as_posix() for p in REPO.rglob("*") if p.is_file() and ".git" not in p.parts]
    return [f for f in files if not f.startswith(EXEMPT_DIRS)]


def _readme_test_paragraph(lines: list[str]) -> set[int]:
    """Line numbers of README's test paragraph: from 'Run the tests' to the next blank line."""
    start = next((i for i, l in enumerate(lines) if l.startswith("Run the tests")), None)
    if start is None:
        return set()
    end = next((i for i in range(start, len(lines)) if not lines[i].strip()), len(lines))
    return set(range(start, end))


def test_shipped_tree_names_no_test_data_or_machine_paths():
    hits = []
    for f in _shipped_files():
        p = REPO / f
        if not p.is_file():
            continue
        data = p.read_bytes()
        if b"\0" in data[:8192]:          # binary (PNG, .npy): no text paths to find
            continue
        lines = data.decode("utf-8", "replace").splitlines()
        skip = _readme_test_paragraph(lines) if f == "README.md" else set()
        for i, line in enumerate(lines):
            if i not in skip and any(s in line for s in FORBIDDEN):
                hits.append(f"{f}:{i + 1}: {line.strip()[:120]}")
    assert not hits, f"{len(hits)} shipped line(s) name a path outside the repository:\n" + "\n".join(hits[:20])


def test_portable_path_writes_files_under_mvbench_data_relative_to_it(tmp_path, monkeypatch):
    from mvbench.datasets.datapaths import expand_data_path, portable_path
    data = tmp_path / "data"
    (data / "wildtrack").mkdir(parents=True)
    monkeypatch.setenv("MVBENCH_DATA", str(data))
    assert portable_path(data / "wildtrack") == "$MVBENCH_DATA/wildtrack"
    assert portable_path(str(data)) == "$MVBENCH_DATA"
    assert portable_path("leaderboard/predictions/x.txt") == "leaderboard/predictions/x.txt"
    assert portable_path(tmp_path / "elsewhere.txt") == str(tmp_path / "elsewhere.txt")
    assert expand_data_path("$MVBENCH_DATA/wildtrack") == str(data / "wildtrack")
    assert expand_data_path("${MVBENCH_DATA}/wildtrack") == str(data / "wildtrack")
    link = tmp_path / "link"
    link.symlink_to(data)
    monkeypatch.setenv("MVBENCH_DATA", str(link))          # the variable through a link
    assert portable_path(data / "wildtrack" / "a b.txt") == "$MVBENCH_DATA/wildtrack/a b.txt"


def test_recorded_command_pastes_into_a_shell_that_expands_mvbench_data(tmp_path, monkeypatch):
    from mvbench.datasets.datapaths import portable_command
    data = tmp_path / "data"          # ($MVBENCH_DATA is left unquoted: a value with spaces would split)
    monkeypatch.setenv("MVBENCH_DATA", str(data))
    cmd = shlex.join(["mvbench", "eval", f"{data}/predictions/p q.txt", f"mvdet={data}/x.txt@mvdet",
                      f"--mask={data}/w/n_mask.npy", "--dataset", "wildtrack", "leaderboard/predictions/b.txt"])
    got = portable_command(cmd)
    assert str(data) not in got
    assert got.startswith("mvbench eval $MVBENCH_DATA") and " mvdet=$MVBENCH_DATA/x.txt@mvdet " in got
    assert " --mask=$MVBENCH_DATA/w/n_mask.npy --dataset wildtrack leaderboard/predictions/b.txt" in got
    words = subprocess.run(["bash", "-c", 'for w in ' + got + '; do printf "%s\\n" "$w"; done'],
                           capture_output=True, text=True, check=True).stdout.splitlines()
    assert words == shlex.split(cmd)          # the shell gives back the very words that ran
    assert portable_command(["a", f"{data}/b"]) == ["a", "$MVBENCH_DATA/b"]


def test_expand_data_path_without_the_variable_is_a_one_line_usage_error(monkeypatch):
    from mvbench.datasets.datapaths import expand_data_path
    monkeypatch.delenv("MVBENCH_DATA", raising=False)
    with pytest.raises(UsageError, match=r"names \$MVBENCH_DATA, which is not set"):
        expand_data_path("$MVBENCH_DATA/wildtrack")
    assert expand_data_path("data/wildtrack") == "data/wildtrack"


def _runs() -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((LB / "runs").glob("*.json"))]


def _recorded_paths(rec: dict) -> list[str]:
    r = rec["result"]
    paths = [m["file"] for m in r["methods"]] + list(rec["verified"].get("files", {}))
    paths += [v for v in (r["settings"].get("root"), r["settings"].get("mask"), r["gt"].get("root"),
                          r["gt"].get("path")) if isinstance(v, str)]
    return paths


def test_shipped_runs_name_data_as_a_user_has_it_and_cite_released_files():
    runs = _runs()
    assert runs
    for rec in runs:
        name = rec["name"]
        assert "--root" not in rec["command"] and "--dataset" in rec["command"], name
        assert rec["command"] == rec["result"]["command"], name
        for p in _recorded_paths(rec):
            assert p.startswith(("$MVBENCH_DATA/", "leaderboard/predictions/")), (name, p)
        for m in rec["result"]["methods"]:
            if m["file"].startswith("$MVBENCH_DATA/predictions/"):      # a released file: repo@commit:path
                assert re.search(r"\b[\w.-]+/[\w.-]+@[0-9a-f]{40}:\S+", rec["method"]["note"]), name
                assert re.fullmatch(r"[0-9a-f]{64}", m["sha256"]), name
        assert rec["method"]["inputs"], name


def test_shipped_runs_reevaluate_only_with_mvbench_data_set(monkeypatch):
    """The runs need $MVBENCH_DATA: without it `check` names the variable, with it they verify
    (tests/test_leaderboard_reeval.py re-runs them all with it set)."""
    from mvbench.leaderboard import collect
    from mvbench.leaderboard.check import reevaluation_problems
    monkeypatch.delenv("MVBENCH_DATA", raising=False)
    boards, entries = collect(LB)
    one = [e for e in entries if e.run is not None and e.run.name == "mvdet-demo-wildtrack-nomask-strict"]
    problems = reevaluation_problems(LB, one)
    assert len(problems) == 1 and "MVBENCH_DATA" in problems[0] and "not set" in problems[0]


def test_add_records_paths_under_mvbench_data_and_check_expands_them(tmp_path, monkeypatch):
    import shutil
    from mvbench.evaluation.run import evaluate_files
    from mvbench.leaderboard import add, collect
    from mvbench.leaderboard.check import reevaluation_problems
    from mvbench.leaderboard.records import load_run
    data = need_data()
    monkeypatch.setenv("MVBENCH_DATA", str(data))
    pred = data / "predictions" / "mvdet_wildtrack" / "test-demo.txt"
    res = tmp_path / "r.json"
    evaluate_files([str(pred)], dataset="wildtrack", bootstrap=20, json_out=str(res))
    assert str(data) in res.read_text()                # eval writes the paths it was given
    board = tmp_path / "lb"
    board.mkdir()
    for f in ("boards.json", "published.csv"):
        shutil.copy(LB / f, board)
    [p] = add(res, board, label="MVDet demo")
    rec = load_run(p).record
    text = p.read_text()
    assert str(data) not in text and str(tmp_path) not in text
    assert rec["result"]["methods"][0]["file"] == "$MVBENCH_DATA/predictions/mvdet_wildtrack/test-demo.txt"
    assert rec["result"]["gt"]["root"] == "$MVBENCH_DATA/wildtrack"
    assert rec["command"].startswith("mvbench eval $MVBENCH_DATA/predictions/mvdet_wildtrack/test-demo.txt")
    assert reevaluation_problems(board, collect(board)[1]) == []
    moved = tmp_path / "elsewhere"                     # another user's data folder: same files, other path
    moved.mkdir()
    for sub in ("wildtrack", "predictions"):
        (moved / sub).symlink_to(data / sub)
    monkeypatch.setenv("MVBENCH_DATA", str(moved))
    assert reevaluation_problems(board, collect(board)[1]) == []
    monkeypatch.delenv("MVBENCH_DATA")
    [problem] = reevaluation_problems(board, collect(board)[1])
    assert "MVBENCH_DATA" in problem and "not set" in problem


# ---------------------------------------------------------------------------------------------
# one row for identical modes, inputs, runs fed ground truth apart
# ---------------------------------------------------------------------------------------------
def _board_section(text: str, title: str) -> str:
    start = text.index(f"\n## {title}\n")
    nxt = text.find("\n## ", start + 1)
    return text[start: nxt if nxt > 0 else len(text)]


def _table_rows(section: str) -> list[dict[str, str]]:
    """The rows of the section's Markdown tables as {column header: cell}."""
    rows, head = [], None
    for line in section.splitlines():
        if not line.startswith("| "):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("| #"):
            head = cells
        elif head is not None:
            rows.append(dict(zip(head, cells)))
    return rows


def test_identical_modes_render_as_one_row_and_differing_modes_as_two():
    text = (LB / "README.md").read_text(encoding="utf-8")
    wt = _board_section(text, "Wildtrack*")
    rows = [r for r in _table_rows(wt) if r["method"].startswith("MVDet (released test-demo.txt)")]
    assert len(rows) == 1 and rows[0]["mode"] == "strict = matlab"
    assert "mvdet-demo-wildtrack-border-strict.json" in rows[0]["source"] and "mvdet-demo-wildtrack-border-matlab.json" in rows[0]["source"]
    assert "mvbench eval $MVBENCH_DATA/predictions/mvdet_wildtrack/test-demo.txt --dataset wildtrack --format mvdet --compat matlab" in wt
    mvx = _board_section(text, "MultiviewX")
    modes = sorted(r["mode"] for r in _table_rows(mvx) if r["method"].startswith("MVDet (early MultiviewX"))
    assert modes == ["matlab", "strict"]          # they differ by one match: two rows


def test_merge_keeps_rows_whose_numbers_differ():
    from mvbench.leaderboard import collect
    from mvbench.leaderboard.rows import merge_identical_modes
    _, entries = collect(LB)
    runs = [e for e in entries if e.run is not None]
    merged = merge_identical_modes(runs)
    assert len(merged) == len(runs) - 10          # 5 Wildtrack files x 2 boards agree; MultiviewX does not
    for e in merged:
        for src in e.also:
            other = next(x for x in runs if x.source == src)
            assert other.counts == e.counts and other.frames == e.frames
            assert all(other.metrics[k] == pytest.approx(v, rel=1e-12) for k, v in e.metrics.items())


def test_runs_fed_ground_truth_are_ranked_in_their_own_section():
    from mvbench.leaderboard.rows import uses_ground_truth
    assert uses_ground_truth("GT boxes + noise") and uses_ground_truth("annotated positions")
    assert not uses_ground_truth("images") and not uses_ground_truth("not stated")
    text = (LB / "README.md").read_text(encoding="utf-8")
    wt = _board_section(text, "Wildtrack*")
    main, _, oracle = wt.partition("### Wildtrack*: runs fed ground truth")
    assert oracle, "no ground-truth section on Wildtrack*"
    main_rows, oracle_rows = _table_rows(main), _table_rows(oracle.split("\n<sup>")[0])
    assert all("GT" not in r["inputs"] for r in main_rows) and all(r["inputs"] == "images" for r in main_rows)
    assert {r["method"].split(" <sup>")[0] for r in oracle_rows} == {
        "mvbench MvCHM baseline (learned standing points)", "mvbench MvCHM baseline (box-bottom standing points)"}
    assert [r["#"] for r in oracle_rows] == ["1", "2"] and all(r["inputs"] == "GT boxes + noise" for r in oracle_rows)
    ranks = {r["method"].split(" <sup>")[0]: r["#"] for r in main_rows}
    assert ranks["MVDeTr"] == "4" and ranks["SHOT"] == "5"   # no oracle run above them
    page = (LB / "index.html").read_text(encoding="utf-8")
    assert 'id="table-wildtrack-border-gt-inputs"' in page and "<th data-key=\"inputs\"" in page


def test_every_shipped_run_states_its_inputs():
    for rec in _runs():
        inputs = rec["method"]["inputs"]
        assert inputs == ("GT boxes + noise" if rec["name"].startswith("mvbench-mvchm-baseline") else "images"), rec["name"]


def test_add_records_inputs_and_refuses_empty_inputs(tmp_path):
    from mvbench.leaderboard.add import _read_source
    p = tmp_path / "r.json"
    p.write_text("{}")
    assert _read_source(p, None, None, "", "", None)[-1] == "images"
    assert _read_source(p, None, None, "", "", "GT boxes + noise")[-1] == "GT boxes + noise"


# ---------------------------------------------------------------------------------------------
# masks
# ---------------------------------------------------------------------------------------------
def test_shipped_masks_record_commands_as_typed_and_cite_mvchm_mask():
    wt = json.loads((REPO / "annotations" / "wildtrack.mask.json").read_text())
    assert wt["command"].startswith("mvbench mask $MVBENCH_DATA/wildtrack ")
    c = wt["report"]["compare"]
    assert c["path"] == "$MVBENCH_DATA/wildtrack/masks/n_mask.npy"
    assert c["source"] == "Jiahao-Ma/MvCHM@adfc74ddea0f0d1f6c4ad79e82328e08cde3d6ba:n_mask.npy"
    assert c["sha256"] == "5ee713dc838feeff97b4ed3b540ac464d965e9c83a92b5782ea4396f164ca1ca"
    mvx = json.loads((REPO / "annotations" / "multiviewx.mask.json").read_text())
    assert mvx["command"] == "mvbench mask $MVBENCH_DATA/multiviewx --method coverage --min-views 3"


def test_mask_command_records_paths_under_mvbench_data(tmp_path, monkeypatch):
    from mvbench.masks.run import mask
    data = need_data()
    monkeypatch.setenv("MVBENCH_DATA", str(data))
    src = data / "wildtrack" / "masks" / "n_mask.npy"
    res = mask(data / "wildtrack", ["import"], import_path=src, import_grid="mvchm-wildtrack", dry_run=True,
               preview=False, command=shlex.join(["mvbench", "mask", str(data / "wildtrack"), "--method",
                                                  "import", "--import", str(src)]))
    meta = res.mask.meta
    assert meta["command"] == ("mvbench mask $MVBENCH_DATA/wildtrack --method import "
                               "--import $MVBENCH_DATA/wildtrack/masks/n_mask.npy")
    imp = meta["parameters"]["import"]
    assert imp["path"] == "$MVBENCH_DATA/wildtrack/masks/n_mask.npy"
    assert imp["source"].startswith("Jiahao-Ma/MvCHM@adfc74dd") and len(imp["sha256"]) == 64


def test_test_data_matches_its_checksums_and_sources():
    """tests/data holds exactly the files SHA256SUMS lists, byte for byte, and SOURCES.md names each
    top-level data folder (a clean clone carries the real data its tests read)."""
    import hashlib

    root = REPO / "tests" / "data"
    listed = {}
    for n, line in enumerate((root / "SHA256SUMS").read_text(encoding="utf-8").splitlines(), 1):
        digest, _, name = line.partition("  ")
        assert len(digest) == 64 and name, f"SHA256SUMS:{n}: not 'sha256  path'"
        listed[name] = digest
    present = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}
    present -= {"SHA256SUMS", "SOURCES.md"}
    assert present == set(listed), (f"unlisted: {sorted(present - set(listed))[:5]}, "
                                    f"missing: {sorted(set(listed) - present)[:5]}")
    bad = [n for n, d in listed.items() if hashlib.sha256((root / n).read_bytes()).hexdigest() != d]
    assert not bad, f"{len(bad)} file(s) differ from SHA256SUMS: {bad[:5]}"
    sources = (root / "SOURCES.md").read_text(encoding="utf-8")
    tops = {n.split("/")[0] for n in listed}
    assert tops and all(f"## {t}/" in sources for t in tops), tops


def test_ci_runs_the_readme_test_command_verbatim_on_the_repository_data():
    """README's second set-up command is the one .ci/run calls, and CI's leaderboard check reads the
    in-repository data (a clean clone has nothing beside it)."""
    lines = (REPO / "README.md").read_text(encoding="utf-8").splitlines()
    start = next(i for i, l in enumerate(lines) if l.startswith("Run the tests"))
    command = next(l.strip() for l in lines[start:] if l.startswith("    "))
    assert "pytest" in command and "MVBENCH_REQUIRE_TEST_DATA=1" in command
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8")
    assert "{ " + command + "; } || exit 1" in ci
    assert 'MVBENCH_DATA="${MVBENCH_DATA:-$PWD/tests/data}" mvbench leaderboard check' in ci
    assert "../shared" not in ci
