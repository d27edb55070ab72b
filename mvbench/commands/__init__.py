"""One module per CLI command; each is a thin wrapper around a Python API function.

A click command says which API function it wraps with :func:`calls`; tests/test_api_is_cli.py
checks that every option of the command is a parameter of that function with the same default
(or, for a command whose function takes option dataclasses, a field of them with the same flag
and default), so a Python caller gets the same behaviour, the same defaults and the same errors.
"""
from __future__ import annotations


def calls(api: str, cli_only: tuple[str, ...] = (), options: tuple[str, ...] = ()):
    """Mark a click command as the CLI of ``api`` ("mvbench.module:function", imported lazily).

    ``cli_only``: option names that only shape the terminal output (e.g. ``quiet``, ``as_json``)
    or pick which function is called (``eval --track``), and so have no API parameter.
    ``options``: the option classes ("mvbench.module:Class", dataclasses whose fields are the
    command's options) that ``api`` takes instead of one parameter per option.
    """
    def deco(cmd):
        cmd.api = api
        cmd.cli_only = tuple(cli_only)
        cmd.option_classes = tuple(options)
        return cmd
    return deco


def options(*decorators):
    """Apply a list of click decorators (``click.option(...)``, ...) as one, first = outermost:
    a command with many options keeps them in a module-level list and its function short."""
    def deco(f):
        for d in reversed(decorators):
            f = d(f)
        return f
    return deco
