"""Render a leaderboard folder into README.md, index.html and leaderboard.png, all or nothing."""
from __future__ import annotations

import os
from contextlib import ExitStack
from pathlib import Path
from typing import Callable, Sequence

from mvbench.errors import OutputExistsError
from mvbench.leaderboard.boards import BoardSet, Entry
from mvbench.leaderboard.folder import CHART, DEFAULT_DIR, check_metric, collect, default_board_dir, select_boards
from mvbench.leaderboard.render import MARKER, render_html, render_markdown


def texts(boards: BoardSet, entries: list[Entry], metric: str, sel: list[str], link_root: str,
          chart_link: bool, tracking=None) -> dict[str, bytes]:
    """README.md and index.html (bytes) of the selected boards; ``tracking``: (tracking boards,
    tracking runs) rendered after them (mvbench.leaderboard.tracking)."""
    from mvbench.leaderboard.tracking import render_track_html, render_track_markdown

    tb, tr = tracking or ([], [])
    md = render_markdown(boards, entries, metric, sel, link_root, CHART if chart_link else None)
    lines = render_track_markdown(tb, tr, link_root)
    if lines:
        md += "\n".join(lines) + "\n"
    return {"README.md": md.encode("utf-8"),
            "index.html": render_html(boards, entries, metric, sel, link_root,
                                      render_track_html(tb, tr, link_root)).encode("utf-8")}


def _makers(board_dir, datasets, metric, link_root, chart, chart_link) -> dict[str, Callable[[], bytes]]:
    """File name -> a function that renders it (so each is made only once everything is read)."""
    check_metric(metric)
    from mvbench.leaderboard.tracking import collect_tracking

    boards, entries = collect(board_dir)
    tracking = collect_tracking(Path(board_dir)) if not datasets else None
    sel = select_boards(boards, datasets)
    link = chart if chart_link is None else chart_link
    made: dict[str, bytes] = {}

    def text(name):
        if not made:
            made.update(texts(boards, entries, metric, sel, link_root, link, tracking))
        return made[name]

    out: dict[str, Callable[[], bytes]] = {n: (lambda n=n: text(n)) for n in ("README.md", "index.html")}
    if chart:
        def png():
            from mvbench.leaderboard.chart import render_chart
            return render_chart(boards, entries, metric, sel)
        out[CHART] = png
    return out


def rendered(board_dir: str | Path = DEFAULT_DIR, datasets: Sequence[str] = (), metric: str = "MODA",
             link_root: str = "", chart: bool = True, chart_link: bool | None = None) -> dict[str, bytes]:
    """The rendered files in memory: {'README.md': ..., 'index.html': ..., 'leaderboard.png': ...}.

    ``chart``: also draw the PNG; ``chart_link``: README shows it (default: when drawn).
    """
    return {name: make() for name, make in _makers(board_dir, datasets, metric, link_root, chart,
                                                   chart_link).items()}


def is_generated(path: Path) -> bool:
    """True when ``path`` is a rendering this tool wrote earlier (so it may be replaced)."""
    from mvbench.fileio import read_bytes
    data = read_bytes(path)
    if path.suffix == ".png":
        from mvbench.leaderboard.chart import HASH_KEY, png_text
        return HASH_KEY in png_text(data)
    return MARKER.encode() in data[:4096]


def render(board_dir: str | Path = DEFAULT_DIR, out: str | Path | None = None,
           datasets: Sequence[str] = (), metric: str = "MODA", force: bool = False,
           chart: bool = True) -> list[Path]:
    """Write README.md, index.html and the chart into ``out`` (default: ``board_dir``).

    Earlier renderings are replaced; any other existing file of those names needs ``force``.
    Links to runs/ and published.csv are made relative to ``out``. Every file is rendered into a
    temporary file first and all are moved into place at the end, so a failure leaves the old
    rendering whole.
    """
    from mvbench.extras import require
    from mvbench.fileio import atomic_open, check_writable, read_bytes

    board_dir, out = Path(board_dir), Path(out) if out is not None else Path(board_dir)
    rel = os.path.relpath(board_dir.resolve(), out.resolve()).replace(os.sep, "/")
    link_root = "" if rel == "." else rel + "/"
    # without a new chart, README still shows the one already there (check() reports it if stale)
    makers = _makers(board_dir, datasets, metric, link_root, chart, chart or (out / CHART).exists())
    if chart:
        require("mvbench leaderboard (its chart, leaderboard.png)", "matplotlib", instead="--no-chart")
    for name in makers:
        p = out / name
        check_writable(p, force=True, parents=True)
        if p.exists() and not force and not is_generated(p):
            raise OutputExistsError("exists and was not written by mvbench leaderboard; refusing to "
                                    "overwrite", p, hint="pass --force to replace it")
    written = []
    with ExitStack() as stack:           # leaving it renames every temporary file into place
        for name, make in makers.items():
            p = out / name
            data = make()
            written.append(p)
            if p.exists() and read_bytes(p) == data:
                continue
            stack.enter_context(atomic_open(p, "wb", force=True, parents=True)).write(data)
    return written


def leaderboard_render(datasets: Sequence[str] = (), metric: str = "MODA", out: str | Path | None = None,
                       board_dir: str | Path | None = None, no_chart: bool = False,
                       force: bool = False) -> list[Path]:
    """`mvbench leaderboard`: render the board folder (default: :func:`default_board_dir`)."""
    return render(board_dir or default_board_dir(), out, tuple(datasets), metric, force=force,
                  chart=not no_chart)
