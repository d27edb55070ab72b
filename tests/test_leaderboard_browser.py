"""leaderboard/index.html in headless Chromium: loads without errors, sorts when a header is clicked.

Needs a Chromium binary (Debian package `chromium`; `.ci/install-chromium` installs it). Skipped
with the reason when absent; MVBENCH_REQUIRE_CHROMIUM=1 turns the skip into a failure.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools" / "leaderboard"))      # headless_chromium.py
from headless_chromium import Chromium, find_chromium  # noqa: E402

PAGE = REPO / "leaderboard" / "index.html"


@pytest.fixture(scope="module")
def page():
    binary = find_chromium()
    if binary is None:
        msg = "Chromium not installed (Debian: apt-get install chromium, or run .ci/install-chromium)"
        if os.environ.get("MVBENCH_REQUIRE_CHROMIUM") == "1":
            pytest.fail(msg + " but MVBENCH_REQUIRE_CHROMIUM=1")
        pytest.skip(msg)
    with Chromium(binary) as browser:
        yield browser.open(PAGE.as_uri())


def _column(page, table: str, key: str) -> list:
    """data-v values of one column, in the row order currently shown."""
    return page.evaluate(
        "(() => { const t = document.getElementById(%r);"
        " const i = Array.from(t.tHead.rows[0].cells).findIndex(c => c.dataset.key === %r);"
        " return Array.from(t.tBodies[0].rows).map(r => r.cells[i].getAttribute('data-v')); })()" % (table, key))


def _nums(vals):
    return [None if v in ("", None) else float(v) for v in vals]


def test_page_loads_without_errors(page):
    assert page.evaluate("document.title") == "mvbench leaderboard"
    n_tables = page.evaluate("document.querySelectorAll('table.lb').length")
    assert n_tables >= 4
    assert page.evaluate("document.documentElement.getAttribute('data-sortable')") == str(n_tables)
    assert page.errors == []


def test_clicking_a_header_sorts_by_that_column(page):
    t = "table-wildtrack-border"
    before = _nums(_column(page, t, "recall"))
    assert before != sorted([v for v in before if v is not None], reverse=True) + [None] * before.count(None)
    page.click(f"#{t} th[data-key=recall]")
    after = _nums(_column(page, t, "recall"))
    values = [v for v in after if v is not None]
    assert values == sorted(values, reverse=True) and after[len(values):] == [None] * after.count(None)
    assert page.evaluate(f"document.querySelector('#{t} th[data-key=recall]').getAttribute('aria-sort')") == "descending"
    page.click(f"#{t} th[data-key=recall]")  # second click: ascending, rows without a value still last
    after = _nums(_column(page, t, "recall"))
    values = [v for v in after if v is not None]
    assert values == sorted(values) and after[len(values):] == [None] * after.count(None)
    page.click(f"#{t} th[data-key=method]")
    names = _column(page, t, "method")
    assert names == sorted(names)
    # the rows moved, not just the cells: each method keeps its own numbers
    moda_by_name = dict(zip(names, _column(page, t, "MODA")))
    page.click(f"#{t} th[data-key=MODA]")
    assert dict(zip(_column(page, t, "method"), _column(page, t, "MODA"))) == moda_by_name
    assert page.errors == []
