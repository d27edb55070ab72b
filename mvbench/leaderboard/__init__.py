"""The leaderboard: quoted (published) numbers and mvbench-computed runs, side by side.

Folder layout (``leaderboard/`` of the repository by default)::

    boards.json        board definitions: dataset, split, frames, radius, modes, mask, accepted GT
    published.csv      quoted rows (MvCHM paper, Table 1), provenance "quoted"
    runs/<name>.json   computed runs: one method of one `mvbench eval --json` result, hashed
    README.md, index.html, leaderboard.png    the rendering (`mvbench leaderboard`)

Modules: ``records`` (hashes, result validation, run files), ``settings`` (the type and values of
each recorded setting), ``boards`` (boards, quoted rows, does a run fit), ``reeval`` (re-run a
recorded evaluation, compare the whole document), ``command`` (the command line rebuilt from the
verified settings), ``text`` (free text: one line, escaped), ``folder`` (collect a folder),
``render`` / ``chart`` (Markdown, HTML, PNG), ``publish`` (write them), ``add``, ``check``.
API: :func:`render`, :func:`add`, :func:`check`, :func:`collect`, and the commands'
:func:`leaderboard_render`, :func:`leaderboard_add`, :func:`leaderboard_check`. See docs/leaderboard.md.
"""
from __future__ import annotations

from mvbench.leaderboard.add import add, leaderboard_add
from mvbench.leaderboard.boards import Board, BoardSet, Entry
from mvbench.leaderboard.check import check, leaderboard_check
from mvbench.leaderboard.folder import CHART, DEFAULT_DIR, OUTPUTS, collect, default_board_dir, select_boards
from mvbench.leaderboard.publish import leaderboard_render, render, rendered
from mvbench.leaderboard.records import METRICS, Run

__all__ = ["render", "rendered", "add", "check", "collect", "select_boards", "default_board_dir",
           "leaderboard_render", "leaderboard_add", "leaderboard_check",
           "DEFAULT_DIR", "OUTPUTS", "CHART",
           "Entry", "Board", "BoardSet", "Run", "METRICS"]
