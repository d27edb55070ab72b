"""The `mvbench` command: a thin click group; each command lives in mvbench/commands/<module>.py.

Commands are imported lazily so that `mvbench --help` and `mvbench eval --help` stay fast and
do not pull in heavy libraries. Every command calls a Python API function of the same name.
"""
from __future__ import annotations

import importlib
import sys

import click

from mvbench._version import __version__
from mvbench.errors import MvbenchError

# name -> (module under mvbench.commands, attribute, one-line help shown by `mvbench --help`)
COMMANDS: dict[str, tuple[str, str, str]] = {
    "info": ("info", "info_cmd", "Describe a dataset folder: kind, cameras, grid, frames, splits."),
    "eval": ("eval", "eval_cmd", "Score detection files: MODA/MODP/precision/recall with CIs."),
    "synth": ("synth", "synth_cmd", "Write a seeded synthetic multiview dataset in the real layout."),
    "demo": ("demo", "demo_cmd", "Run the whole pipeline on a built-in synthetic demo."),
    "check-calib": ("check_calib", "check_calib_cmd", "Check a rig's calibration against its annotations."),
    "mask": ("mask", "mask_cmd", "Generate, import or compare ground-plane evaluation masks."),
    "detections": ("detections", "detections_cmd", "Make or convert per-view 2D detection files."),
    "annotate-outside": ("annotate_outside", "annotate_outside_cmd",
                         "Propose annotations of people outside the detection area."),
    "baseline": ("baseline", "baseline_cmd", "Train / run the reference MvCHM baseline."),
    "leaderboard": ("leaderboard", "leaderboard_cmd", "Render or extend the leaderboard."),
    "track": ("track", "track_cmd", "Turn a detection file into ground-plane tracks (reference tracker)."),
}


def _not_available(name: str) -> click.Command:
    @click.command(name=name, help=COMMANDS[name][2] + " (not yet available)",
                   context_settings={"ignore_unknown_options": True, "allow_extra_args": True})
    def stub(**_):
        click.echo(f"mvbench {name}: not yet available in mvbench {__version__}", err=True)
        sys.exit(2)
    return stub


class LazyGroup(click.Group):
    def list_commands(self, ctx):
        return sorted(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        module, attr, _ = COMMANDS[name]
        try:
            mod = importlib.import_module(f"mvbench.commands.{module}")
        except ModuleNotFoundError as e:
            if e.name == f"mvbench.commands.{module}":
                return _not_available(name)
            raise
        return getattr(mod, attr)

    def format_commands(self, ctx, formatter):
        rows = [(n, COMMANDS[n][2]) for n in self.list_commands(ctx)]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="mvbench")
def cli():
    """mvbench: datasets, geometry checks, masks and evaluation for multiview pedestrian detection.

    All world coordinates are metres. Run `mvbench COMMAND --help` for a command's options.
    """


def main(argv=None) -> None:
    """Console entry point: user errors become one line on stderr and exit status 2.

    numpy's floating-point RuntimeWarnings (an empty mean, a 0/0 where NaN is the intended
    "undefined") never reach the terminal: every metric that can be undefined is reported as
    such by mvbench itself.
    """
    import warnings

    warnings.filterwarnings("ignore", category=RuntimeWarning)
    try:
        cli.main(args=argv, prog_name="mvbench", standalone_mode=False)
    except MvbenchError as e:
        click.echo(f"mvbench: error: {e}", err=True)
        sys.exit(2)
    except click.exceptions.Abort:
        click.echo("mvbench: aborted", err=True)
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(2 if e.exit_code in (1, 2) else e.exit_code)
    except click.exceptions.Exit as e:
        sys.exit(e.exit_code)
    except ImportError as e:             # a library of an optional extra that no check caught
        from mvbench.extras import extra_of_import_error, missing_message
        top = extra_of_import_error(e)
        if top is None:
            raise
        click.echo(f"mvbench: error: {missing_message(_command_words(argv), [top])}", err=True)
        sys.exit(2)
    except BrokenPipeError:
        sys.exit(0)
    except KeyboardInterrupt:
        sys.exit(130)


def _command_words(argv) -> str:
    """'mvbench baseline train' for the arguments of a command line (the command and subcommand)."""
    args = list(sys.argv[1:] if argv is None else argv)
    words = ["mvbench"]
    if args and args[0] in COMMANDS:
        words.append(args[0])
        cmd = cli.get_command(None, args[0])
        if isinstance(cmd, click.Group) and len(args) > 1 and args[1] in cmd.list_commands(None):
            words.append(args[1])
    return " ".join(words)
