"""The command line a run shows, rebuilt from its verified settings (never taken on trust).

A result's ``command`` is free text that ``mvbench eval`` wrote; nothing re-runs it. A run therefore
records, and the leaderboard shows, the canonical command line of the options its re-evaluation
runs (:func:`mvbench.leaderboard.reeval.recorded_options`, the same table of options ``mvbench
eval`` writes its own line from): ``add`` writes it, and every loader refuses a run whose
``command`` is not that line (:func:`check_command`), so an edited command cannot be shown.
"""
from __future__ import annotations

import shlex

from mvbench.errors import FormatError

#: tracking options of the recorded settings -> (``mvbench eval --track`` flag), in --help order
TRACK_FLAGS = (("dataset", "--dataset"), ("root", "--root"), ("gt", "--gt"), ("gt_format", "--gt-format"),
               ("split", "--split"), ("format", "--format"), ("radius", "--radius"), ("ci", "--ci"),
               ("bootstrap", "--bootstrap"), ("block", "--block"), ("seed", "--seed"))


def _track_defaults() -> dict:
    from mvbench.tracking.metrics import DEFAULT_RADIUS
    from mvbench.tracking.statistics import DEFAULT_BLOCK
    return {"split": "test", "gt_format": "auto", "format": "auto", "radius": DEFAULT_RADIUS, "ci": 95.0,
            "bootstrap": 1000, "block": DEFAULT_BLOCK, "seed": 0}


#: what ``mvbench eval --track`` scores when a TRACK_FLAGS option is left out (with --root or
#: --dataset: the test split; the bootstrap block of the tracking statistics)
TRACK_DEFAULTS = _track_defaults()


def eval_command(result: dict) -> str:
    """``mvbench eval ...`` of a detection result's methods and settings (paths as recorded)."""
    from mvbench.datasets.datapaths import shell_join
    from mvbench.evaluation.run import COMMAND_OPTIONS, _command_line
    from mvbench.leaderboard.reeval import recorded_options

    preds, opts = recorded_options(result)
    args = {name: default for name, _, default in COMMAND_OPTIONS}
    args.update({k: v for k, v in opts.items() if k in args})
    args["preds"] = preds
    return shell_join(shlex.split(_command_line(args)))


def track_command(result: dict) -> str:
    """``mvbench eval --track ...`` of a tracking result's methods and the options its
    re-evaluation passes to :func:`mvbench.tracking.eval_files.evaluate_tracks` (those that
    differ from :data:`TRACK_DEFAULTS`)."""
    from mvbench.datasets.datapaths import shell_join
    from mvbench.leaderboard.tracking import track_options

    preds, kw = track_options(result)
    words = ["mvbench", "eval", "--track", *preds]
    for key, flag in TRACK_FLAGS:
        v = kw.get(key)
        if v is not None and v != TRACK_DEFAULTS.get(key):
            words += [flag, f"{v:g}" if isinstance(v, float) else str(v)]
    return shell_join(words)


def check_command(record: dict, expected: str, path) -> None:
    """FormatError unless the run file's and its result's ``command`` are ``expected``."""
    for where, cmd in (("command", record.get("command")), ("result.command", record["result"].get("command"))):
        if cmd != expected:
            raise FormatError(f"{where} {str(cmd)[:80]!r} is not the command line of the run's settings "
                              f"({expected[:80]!r}…): the command is rebuilt from the verified settings", path,
                              hint="re-create it with `mvbench leaderboard add RESULT.json --force`")
