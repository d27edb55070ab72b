"""`mvbench leaderboard [--dataset ...] [--metric MODA] [--out DIR]`, `... add RESULT.json`, `... check`.

Thin click layer over :mod:`mvbench.leaderboard` (leaderboard_render / leaderboard_add / leaderboard_check).
"""
from __future__ import annotations

import click

from mvbench.commands import calls
from mvbench.evaluation.metrics import BOARD_METRICS as METRICS


@calls("mvbench.leaderboard.publish:leaderboard_render")
@click.group("leaderboard", invoke_without_command=True)
@click.option("--dataset", "datasets", multiple=True, default=(), metavar="NAME",
              help="Only these boards: a dataset (wildtrack, multiviewx, wildtrack+, multiviewx+, "
                   "collection: every collection board) or a board id; repeatable. Default: every board.")
@click.option("--metric", type=click.Choice(METRICS), default="MODA", show_default=True,
              help="Sort by (and chart) this metric.")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Folder for README.md, index.html, leaderboard.png (default: the board folder).")
@click.option("--board-dir", type=click.Path(file_okay=False), default=None,
              help="The leaderboard folder (boards.json, published.csv, runs/). Default: ./leaderboard, "
                   "else the one in the mvbench repository.")
@click.option("--no-chart", is_flag=True, default=False, help="Skip the bar chart (no matplotlib needed).")
@click.option("--force", is_flag=True, default=False, help="Replace output files that mvbench did not write.")
@click.pass_context
def leaderboard_cmd(ctx, datasets, metric, out, board_dir, no_chart, force):
    """Render the leaderboard: quoted (paper) and computed (mvbench eval) results per board.

    Writes README.md (Markdown tables), index.html (static, sortable, offline) and
    leaderboard.png (bar chart with CIs). Subcommands: `add RESULT.json` adds a run (after
    re-running its evaluation), `check` re-evaluates every run and checks the rendering.
    """
    ctx.ensure_object(dict)["board_dir"] = board_dir
    if ctx.invoked_subcommand is not None:
        return
    from mvbench.leaderboard.publish import leaderboard_render
    for p in leaderboard_render(datasets=datasets, metric=metric, out=out, board_dir=board_dir,
                                no_chart=no_chart, force=force):
        click.echo(f"wrote {p}")


@calls("mvbench.leaderboard.add:leaderboard_add")
@leaderboard_cmd.command("add")
@click.argument("result", type=click.Path(dir_okay=False))
@click.option("--board", default=None, help="Board id (default: the one board the result's settings fit).")
@click.option("--method", default=None, help="Which method of the result (default: all, one run each).")
@click.option("--name", default=None, help="Run name = file name under runs/ (default: label-board-mode).")
@click.option("--label", default=None, help="Method name shown on the board (default: the result's).")
@click.option("--citation", default="", help="Reference for the method, shown with the run.")
@click.option("--note", default="", help="A short note shown under the method name.")
@click.option("--board-dir", type=click.Path(file_okay=False), default=None,
              help="The leaderboard folder (default: the group's --board-dir).")
@click.option("--no-render", is_flag=True, default=False, help="Do not re-render the leaderboard afterwards.")
@click.option("--force", is_flag=True, default=False, help="Replace a run of the same name.")
@click.option("--inputs", default=None, metavar="TEXT",
              help="What the method was given (default: images). Inputs naming GT (e.g. 'GT boxes + "
                   "noise') rank the run in its own section, apart from methods that see only images.")
@click.pass_context
def add_cmd(ctx, result, board, method, name, label, citation, note, board_dir, no_render, force, inputs):
    """Validate RESULT.json (from `mvbench eval --json`), re-run its evaluation, add runs/<name>.json."""
    from mvbench.leaderboard.add import leaderboard_add
    added, written = leaderboard_add(result, board=board, method=method, name=name, label=label,
                                     citation=citation, note=note, board_dir=board_dir or ctx.obj["board_dir"],
                                     no_render=no_render, force=force, inputs=inputs)
    for p in added:
        click.echo(f"added {p}")
    for p in written:
        click.echo(f"wrote {p}")


@calls("mvbench.leaderboard.check:leaderboard_check")
@leaderboard_cmd.command("check")
@click.option("--board-dir", type=click.Path(file_okay=False), default=None,
              help="The leaderboard folder (default: the group's --board-dir).")
@click.pass_context
def check_cmd(ctx, board_dir):
    """Re-evaluate every run (numbers, hashes, board settings); check the rendering is up to date."""
    from mvbench.errors import MvbenchError
    from mvbench.leaderboard.check import leaderboard_check
    from mvbench.leaderboard.folder import default_board_dir
    d = board_dir or ctx.obj["board_dir"] or default_board_dir()
    problems = leaderboard_check(board_dir=d)
    for p in problems:
        click.echo(p, err=True)
    if problems:
        raise MvbenchError(f"{len(problems)} problem(s) in {d}")
    click.echo(f"{d}: every run re-evaluated and verified; rendering up to date")
