"""The leaderboard: quoted table vs the paper, committed rendering up to date, rendering content."""
from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

from mvbench.leaderboard import check, collect, render, rendered
from mvbench.leaderboard.chart import HASH_KEY, png_text
from mvbench.leaderboard.render import data_hash

REPO = Path(__file__).resolve().parents[1]
LB = REPO / "leaderboard"
PAPER = REPO.parent / "shared" / "paper" / "mvchm-paper.tex"
COLUMNS = ["wildtrack-border", "multiviewx", "wildtrack-plus-border", "multiviewx-plus"]
METHODS = {"RCNN & clustering", "Deep-Occlusion", "MVDet", "SHOT", "MVDeTr", "3DROM", "MvCHM"}


def _paper_table() -> dict[tuple[str, str], list[str | None]]:
    """Table 1 read from the LaTeX source: (board, cite key) -> 4 values (None for '-')."""
    if not PAPER.exists():
        pytest.skip(f"paper source not found: {PAPER}")
    tex = PAPER.read_text(encoding="utf-8")
    body = tex[tex.index(r"\label{PerformanceComparison}") - 6000: tex.index(r"\label{PerformanceComparison}")]
    body = body[body.index(r"\begin{tabular}"): body.index(r"\end{tabular}")]
    halves = body.split(r"Wildtrack+$^*$")
    assert len(halves) == 2
    out = {}
    for half, boards in zip(halves, (COLUMNS[:2], COLUMNS[2:])):
        for line in half.splitlines():
            line = line.replace(r"\&", "and")
            if "&" not in line or "\\quad" not in line or "multicolumn" in line or "MODA" in line:
                continue
            name_cell = line.split("&")[0]
            m = re.search(r"\\cite\{([^}]+)\}", name_cell)
            key = m.group(1) if m else ("mvchm" if "MvCHM" in name_cell else None)
            assert key, line
            cells = [c for c in line.split("&")[1:]]
            cells = [c for c in cells if "\\quad" not in c or re.search(r"\d", c)]
            vals = []
            for c in cells:
                num = re.findall(r"\d+\.\d", c)
                vals.append(num[0] if num else None)
            assert len(vals) == 8, line
            out[(boards[0], key)] = vals[:4]
            out[(boards[1], key)] = vals[4:]
    return out


def _published() -> list[dict]:
    with open(LB / "published.csv", newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_published_csv_equals_table_1_of_the_paper():
    table = _paper_table()
    rows = _published()
    assert len(table) == 28 and len(rows) == 28
    got = {(r["board"], r["cite_key"]): [r[k] or None for k in ("MODA", "MODP", "precision", "recall")] for r in rows}
    assert got == table


def test_published_rows_carry_citation_mask_and_provenance():
    rows = _published()
    for r in rows:
        assert r["provenance"] == "quoted"
        assert r["citation"].strip() and r["cite_key"].strip()
        assert r["mask"] == ("mvchm-border" if r["board"].endswith("-border") else "none")
        assert r["table_column"].endswith("*") == r["board"].endswith("-border")
    for board in COLUMNS:
        assert {r["method"] for r in rows if r["board"] == board} == METHODS
    # the § rows (the MvCHM authors' own runs of RCNN & clustering) say so
    sect = {r["board"] for r in rows if "§" in r["note"]}
    assert sect == {"wildtrack-border", "wildtrack-plus-border", "multiviewx-plus"}


def test_committed_rendering_is_up_to_date(tmp_path, data_env):
    pytest.importorskip("matplotlib")              # the chart (core-only minimum-versions job)
    fresh = rendered(LB, link_root="")
    for name, data in fresh.items():
        (tmp_path / name).write_bytes(data)
    for name in ("README.md", "index.html"):
        committed = (LB / name).read_bytes()
        assert committed == (tmp_path / name).read_bytes(), (
            f"leaderboard/{name} is out of date: run `mvbench leaderboard` and commit it")
    boards, entries = collect(LB)
    want = data_hash(boards, entries, "MODA", boards.ids())
    assert png_text((LB / "leaderboard.png").read_bytes()).get(HASH_KEY) == want, \
        "leaderboard/leaderboard.png is out of date: run `mvbench leaderboard`"
    assert png_text((tmp_path / "leaderboard.png").read_bytes()).get(HASH_KEY) == want
    assert check(LB) == []


def test_readme_lists_every_quoted_number():
    text = (LB / "README.md").read_text(encoding="utf-8")
    sections = {m.group(1): m.start() for m in re.finditer(r'<a id="([^"]+)"></a>', text)}
    order = sorted(sections, key=sections.get)
    for r in _published():
        b = r["board"]
        i = order.index(b)
        part = text[sections[b]: sections[order[i + 1]] if i + 1 < len(order) else len(text)]
        row = next((ln for ln in part.splitlines()
                    if ln.startswith("|") and f"| {r['method'].replace('|', '')}" in ln and "| quoted |" in ln), None)
        assert row is not None, (b, r["method"])
        for k in ("MODA", "MODP", "precision", "recall"):
            assert f"| {r[k] or '–'} |" in row, (b, r["method"], k, row)


def test_readme_shows_computed_runs_with_confidence_intervals():
    boards, entries = collect(LB)
    computed = [e for e in entries if e.provenance == "computed"]
    assert computed, "no computed runs in leaderboard/runs"
    text = (LB / "README.md").read_text(encoding="utf-8")
    for e in computed:
        lo, hi = e.ci["MODA"]
        assert f"{e.metrics['MODA']:.1f} ({lo:.1f}–{hi:.1f})" in text
        assert e.source in text


def test_rendering_is_deterministic_and_sorted(tmp_path):
    a = rendered(LB, chart=False)
    b = rendered(LB, chart=False)
    assert a == b
    boards, entries = collect(LB)
    text = a["README.md"].decode()
    # within the first board, ranked rows appear in non-increasing MODA order
    part = text.split("## ")[1]
    modas = [float(row.split("|")[3].split()[0]) for row in part.splitlines()
             if row.startswith("| ") and row.split("|")[1].strip().isdigit()]
    assert modas == sorted(modas, reverse=True) and len(modas) >= 7


def test_metric_and_dataset_options_select_and_sort(tmp_path):
    files = render(LB, tmp_path, datasets=["multiviewx"], metric="precision", chart=False)
    text = (tmp_path / "README.md").read_text()
    assert "## MultiviewX" in text and "## Wildtrack*" not in text
    part = text.split("## MultiviewX")[1]
    precs = [float(row.split("|")[5].split()[0]) for row in part.splitlines()
             if row.startswith("| ") and row.split("|")[1].strip().isdigit()]
    assert precs == sorted(precs, reverse=True)
    # links point back at the board folder from the other output folder
    assert "](../" in text or "](/" in text
    assert {p.name for p in files} == {"README.md", "index.html"}


def test_html_is_self_contained():
    page = (LB / "index.html").read_text(encoding="utf-8")
    assert "<table" in page and "<script>" in page
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)
    assert "<link" not in page and "@import" not in page and "url(" not in page
    assert not re.search(r"<script[^>]+src=", page)


def test_render_refuses_to_overwrite_foreign_files(tmp_path):
    from mvbench.errors import OutputExistsError
    (tmp_path / "README.md").write_text("my notes\n")
    with pytest.raises(OutputExistsError):
        render(LB, tmp_path, chart=False)
    assert (tmp_path / "README.md").read_text() == "my notes\n"
    render(LB, tmp_path, chart=False, force=True)
    render(LB, tmp_path, chart=False)  # its own rendering is replaced without --force
    assert "generated by mvbench leaderboard" in (tmp_path / "README.md").read_text()


def test_cli_renders_checks_and_rejects_unknown_board(tmp_path, data_env):
    import subprocess
    import sys
    run = lambda *a: subprocess.run([sys.executable, "-m", "mvbench", "leaderboard", "--board-dir", str(LB), *a],
                                    capture_output=True, text=True)
    r = run("--out", str(tmp_path), "--dataset", "wildtrack", "--metric", "recall", "--no-chart")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "README.md").read_text()
    assert "## Wildtrack*" in text and "## Wildtrack (no mask)" in text and "## MultiviewX" not in text
    assert "best first by **recall**" in text
    r = run("check")
    import importlib.util
    if importlib.util.find_spec("matplotlib") is not None:
        assert r.returncode == 0 and "up to date" in r.stdout, r.stderr
    else:   # the core install verifies every run but cannot redraw leaderboard.png: it says so, exit 2
        assert r.returncode == 2 and "1 problem(s)" in r.stderr, r.stderr
        assert 'leaderboard.png: cannot be compared with a fresh drawing: matplotlib is not installed (pip install ' \
            '"mvbench[images]")' in r.stderr
    r = run("--dataset", "kitti", "--out", str(tmp_path))
    assert r.returncode == 2 and "matches no board" in r.stderr and len(r.stderr.strip().splitlines()) == 1
