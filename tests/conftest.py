"""Shared fixtures: where the real data lives (tests/data in the repository, or $MVBENCH_TEST_DATA)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _data_root() -> Path:
    """tests/data (the real files the suite reads, copied with their sources: tests/data/SOURCES.md);
    MVBENCH_TEST_DATA names another folder of the same layout."""
    env = os.environ.get("MVBENCH_TEST_DATA")
    return Path(env).resolve() if env else REPO / "tests" / "data"


DATA = _data_root()
# mvbench's cache of parsed files (mvbench.datasets.cache): one of the test run's own, never the user's
if "MVBENCH_CACHE" not in os.environ:
    import atexit
    import shutil
    import tempfile

    os.environ["MVBENCH_CACHE"] = tempfile.mkdtemp(prefix="mvbench-test-cache-")
    atexit.register(shutil.rmtree, os.environ["MVBENCH_CACHE"], True)
# recorded leaderboard paths read $MVBENCH_DATA/...: the same data folder
os.environ.setdefault("MVBENCH_DATA", str(DATA))


def need_data(*parts: str) -> Path:
    """Path under the real test data; skip when absent, fail when MVBENCH_REQUIRE_TEST_DATA=1."""
    p = DATA.joinpath(*parts)
    if not p.exists():
        msg = f"real test data not found: {p}"
        if os.environ.get("MVBENCH_REQUIRE_TEST_DATA") == "1":
            pytest.fail(msg + " (MVBENCH_REQUIRE_TEST_DATA=1)")
        pytest.skip(msg)
    return p


@pytest.fixture
def data_env(monkeypatch) -> Path:
    """MVBENCH_DATA set to the test data: the shipped leaderboard runs name their released prediction
    files and datasets as $MVBENCH_DATA/..., as a user's would (CI sets it the same way)."""
    root = need_data()
    monkeypatch.setenv("MVBENCH_DATA", str(root))
    return root


@pytest.fixture(scope="session")
def data_root() -> Path:
    return need_data()


@pytest.fixture(scope="session")
def wildtrack_root() -> Path:
    return need_data("wildtrack")


@pytest.fixture(scope="session")
def predictions_root() -> Path:
    return need_data("predictions")


@pytest.fixture(scope="session")
def wildtrack():
    """The real Wildtrack dataset, loaded once (read only: do not mutate it in a test)."""
    from mvbench.datasets import load_dataset
    return load_dataset(need_data("wildtrack"))


@pytest.fixture(scope="session")
def mvx_plus():
    """The real MultiviewX+ sample, loaded once (read only)."""
    from mvbench.datasets import load_dataset
    return load_dataset(need_data("multiviewx_plus_demo"))


@pytest.fixture()
def board(tmp_path):
    """An empty leaderboard folder with the repository's boards and quoted table (no runs)."""
    import shutil
    d = tmp_path / "lb"
    d.mkdir()
    for name in ("boards.json", "published.csv"):
        shutil.copy(REPO / "leaderboard" / name, d)
    return d
