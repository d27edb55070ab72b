"""`mvbench leaderboard check`: every run re-evaluated, and the committed rendering up to date."""
from __future__ import annotations

from pathlib import Path

from mvbench.leaderboard.folder import CHART, DEFAULT_DIR, collect, default_board_dir


def reevaluation_problems(board_dir: Path, entries) -> list[str]:
    """One line per run whose numbers a fresh evaluation does not reproduce (or cannot be re-run)."""
    from mvbench.errors import MvbenchError
    from mvbench.leaderboard.reeval import verify_by_reevaluation

    problems = []
    done: dict[str, str | None] = {}          # result_sha256 -> problem (a result shared by runs)
    for e in entries:
        if e.run is None:
            continue
        key = e.run.record["result_sha256"]
        if key not in done:
            try:
                verify_by_reevaluation(e.run.result, e.run.path, (board_dir.parent, e.run.path.parent))
                done[key] = None
            except MvbenchError as err:
                done[key] = str(err)
        if done[key] is not None:
            problems.append(done[key] if done[key].startswith(str(e.run.path)) else f"{e.run.path}: {done[key]}")
    return problems


def portability_problems(runs, base=None) -> list[str]:
    """One line per run (a detection or tracking run: ``.path``, ``.record``) that names paths only
    the machine that added it has (:func:`mvbench.leaderboard.provenance.machine_paths`)."""
    from mvbench.leaderboard.provenance import machine_paths

    out = []
    for r in runs:
        bad = machine_paths(r.record["result"], base)
        if bad:
            out.append(f"{r.path}: names paths that only one machine has ({', '.join(bad[:3])}); nobody else can "
                       "re-check it: record them under $MVBENCH_DATA or inside the repository and add it again")
    return out


def check(board_dir: str | Path = DEFAULT_DIR) -> list[str]:
    """Problems with a leaderboard folder: bad/edited runs (raised), runs that name paths of one
    machine only, runs whose numbers a fresh evaluation does not reproduce and stale renderings
    (listed).

    README.md and index.html must equal a fresh rendering byte for byte; the chart must carry the
    fresh data hash (its pixels depend on the matplotlib build, so they are not compared). Every
    dataset file is parsed afresh (mvbench's cache of parsed files is not used).
    """
    from mvbench.datasets import cache

    with cache.disabled():
        return _check(Path(board_dir))


def _check(d: Path) -> list[str]:
    from mvbench.fileio import read_bytes
    from mvbench.leaderboard.chart import HASH_KEY, png_text
    from mvbench.leaderboard.publish import texts
    from mvbench.leaderboard.render import data_hash

    from mvbench.leaderboard.tracking import collect_tracking, track_problems

    boards, entries = collect(d)
    tracking = collect_tracking(d)                       # (boards, runs)
    runs = [e.run for e in entries if e.run is not None] + list(tracking[1])
    problems = portability_problems(runs, d.absolute().parent) + reevaluation_problems(d, entries) + track_problems(d)
    fresh = texts(boards, entries, "MODA", boards.ids(), "", True, tracking)
    h = data_hash(boards, entries, "MODA", boards.ids())
    for name, data in fresh.items():
        p = d / name
        if not p.exists():
            problems.append(f"{p}: missing; run `mvbench leaderboard`")
        elif read_bytes(p) != data:
            problems.append(f"{p}: out of date; run `mvbench leaderboard` and commit the result")
    p = d / CHART
    if not p.exists():
        problems.append(f"{p}: missing; run `mvbench leaderboard`")
    elif png_text(read_bytes(p)).get(HASH_KEY) != h:
        problems.append(f"{p}: out of date (data sha256 differs); run `mvbench leaderboard`")
    else:
        why = chart_differs(read_bytes(p), boards, entries)
        if why:
            problems.append(f"{p}: {why}; run `mvbench leaderboard`")
    return problems


def chart_differs(committed: bytes, boards, entries) -> str | None:
    """Why the committed chart is not a drawing of the current data (None: it is). Its embedded
    data hash is only a label, so the picture itself is compared with a fresh rendering: the same
    bytes, or the same size with nearly every pixel alike (FreeType builds shift text edges)."""
    from mvbench.leaderboard.chart import render_chart, same_picture
    try:
        fresh = render_chart(boards, entries, "MODA", boards.ids())
    except ImportError:
        return 'cannot be compared with a fresh drawing: matplotlib is not installed (pip install "mvbench[images]")'
    if committed == fresh:
        return None
    return None if same_picture(committed, fresh) else "is not a drawing of the current data (its pixels differ from a fresh rendering)"


def leaderboard_check(board_dir: str | Path | None = None) -> list[str]:
    """`mvbench leaderboard check`: the problems found (empty: every run re-evaluated and verified)."""
    return check(board_dir or default_board_dir())
