"""A leaderboard folder: where it is, and its boards and entries (quoted rows, then verified runs)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from mvbench.errors import FormatError, UsageError
from mvbench.leaderboard.boards import (BoardSet, Entry, board_mismatches, load_boards, load_published,
                                        normalise_dataset, run_entry)
from mvbench.evaluation.metrics import BOARD_METRICS as METRICS
from mvbench.leaderboard.records import Run, load_runs

DEFAULT_DIR = Path("leaderboard")
CHART = "leaderboard.png"
OUTPUTS = ("README.md", "index.html", CHART)


def default_board_dir() -> Path:
    """./leaderboard when it holds boards.json, else the leaderboard/ beside the installed package."""
    here = DEFAULT_DIR
    if (here / "boards.json").exists():
        return here
    import mvbench
    repo = Path(mvbench.__file__).resolve().parents[1] / "leaderboard"
    return repo if (repo / "boards.json").exists() else here


def _runs_on_boards(boards: BoardSet, runs: list[Run]) -> None:
    """Every run names an existing board and still fits it (boards.json may have changed)."""
    for r in runs:
        if r.board not in boards.ids():
            raise FormatError(f"names board {r.board!r}, which boards.json does not define", r.path)
        v = r.record.get("verified") or {}
        why = board_mismatches(boards.get(r.board), boards, r.result, r.method,
                               set(v.get("mask_sha256") or []), v.get("frames"))
        if why:
            raise FormatError(f"no longer fits board {r.board!r}: " + "; ".join(why), r.path)


def collect(board_dir: str | Path = DEFAULT_DIR) -> tuple[BoardSet, list[Entry]]:
    """Boards and every entry (quoted rows, then verified runs) of a leaderboard folder."""
    d = Path(board_dir)
    boards = load_boards(d)
    entries = load_published(d, boards)
    runs = load_runs(d / "runs")
    _runs_on_boards(boards, runs)
    entries += [run_entry(r, boards.get(r.board)) for r in runs]
    return boards, entries


def select_boards(boards: BoardSet, datasets: Sequence[str] = ()) -> list[str]:
    """Board ids for ``--dataset`` values (a board id, or a dataset name = all its boards)."""
    if not datasets:
        return boards.ids()
    out: list[str] = []
    for want in datasets:
        kind = normalise_dataset(want)
        ids = [b.id for b in boards.boards if b.dataset == kind]          # a dataset: all its boards
        if not ids:
            ids = [b.id for b in boards.boards if want in (b.id, b.title)]  # else one board
        if not ids:
            raise UsageError(f"--dataset {want!r} matches no board",
                             hint="datasets: " + ", ".join(sorted({b.dataset for b in boards.boards}))
                                  + "; boards: " + ", ".join(boards.ids()))
        out += [i for i in ids if i not in out]
    return [i for i in boards.ids() if i in out]


def check_metric(metric: str) -> str:
    if metric not in METRICS:
        raise UsageError(f"--metric {metric!r}: choose one of {', '.join(METRICS)}")
    return metric
