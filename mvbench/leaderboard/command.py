"""The command line a run shows, rebuilt from its verified settings (never taken on trust).

A result's ``command`` is free text that ``mvbench eval`` wrote; nothing re-runs it. A run therefore
records, and the leaderboard shows, the canonical command line of the options its re-evaluation
runs (:func:`mvbench.leaderboard.reeval.recorded_options`: options rebuilt by
:meth:`mvbench.evaluation.options.EvalOptions.from_settings`, whose ``command_line`` is the line
``mvbench eval`` writes): ``add`` writes it, and every loader refuses a run whose
``command`` is not that line (:func:`check_command`), so an edited command cannot be shown.
"""
from __future__ import annotations

import shlex

from mvbench.errors import FormatError


def eval_command(result: dict) -> str:
    """``mvbench eval ...`` of a detection result's methods and settings (paths as recorded)."""
    from mvbench.datasets.datapaths import shell_join
    from mvbench.leaderboard.reeval import recorded_options

    preds, opts = recorded_options(result)
    return shell_join(shlex.split(opts.command_line(preds)))


def track_command(result: dict) -> str:
    """``mvbench eval --track ...`` of a tracking result's methods and the options its
    re-evaluation passes to :func:`mvbench.tracking.eval_files.evaluate_tracks`: each option whose
    value as scored (:meth:`~mvbench.tracking.options.TrackOptions.effective`) differs from what
    leaving it out scores, in field order, numbers written short (``0.5``, ``90``)."""
    from dataclasses import fields

    from mvbench.datasets.datapaths import shell_join
    from mvbench.leaderboard.tracking import track_options
    from mvbench.tracking.options import TrackOptions

    preds, opts = track_options(result)
    left_out = TrackOptions()
    words = ["mvbench", "eval", "--track", *preds]
    for f in fields(TrackOptions):
        v = opts.effective(f.name)
        if v is None or v is False or v == left_out.effective(f.name):
            continue
        words += [f.metadata["flag"]] + ([] if v is True else [f"{v:g}" if isinstance(v, float) else str(v)])
    return shell_join(words)


def check_command(record: dict, expected: str, path) -> None:
    """FormatError unless the run file's and its result's ``command`` are ``expected``."""
    for where, cmd in (("command", record.get("command")), ("result.command", record["result"].get("command"))):
        if cmd != expected:
            raise FormatError(f"{where} {str(cmd)[:80]!r} is not the command line of the run's settings "
                              f"({expected[:80]!r}…): the command is rebuilt from the verified settings", path,
                              hint="re-create it with `mvbench leaderboard add RESULT.json --force`")
