"""The API is the CLI: every command wraps one Python function with the same parameters and defaults
(or, for `mvbench eval`, option dataclasses whose fields are the command's options)."""
from __future__ import annotations

import dataclasses
import importlib
import inspect

import click
import pytest

from mvbench.cli import COMMANDS, cli


def _leaves():
    out = []
    for name in sorted(COMMANDS):
        cmd = cli.get_command(None, name)
        if isinstance(cmd, click.Group):
            if cmd.invoke_without_command:          # the group itself does something (e.g. render)
                out.append((name, cmd))
            out += [(f"{name} {sub}", c) for sub, c in sorted(cmd.commands.items())]
        else:
            out.append((name, cmd))
    return out


LEAVES = _leaves()


def _norm(v):
    """None, () and [] are the same "nothing given"; tuples and lists compare as tuples."""
    if v is None or (isinstance(v, (tuple, list)) and len(v) == 0):
        return None
    return tuple(v) if isinstance(v, (tuple, list)) else v


def _same_default(click_default, api_default):
    a, b = _norm(click_default), _norm(api_default)
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    return a == b


def _click_default(p):
    default = p.default() if callable(p.default) else p.default
    if "UNSET" in repr(default):       # click >= 8.2 leaves a flag's implicit default unset
        default = False if getattr(p, "is_flag", False) else None
    return default


def _option_classes(cmd) -> list:
    return [getattr(importlib.import_module(spec.split(":")[0]), spec.split(":")[1])
            for spec in getattr(cmd, "option_classes", ())]


PLAIN = [(n, c) for n, c in LEAVES if not _option_classes(c)]
WITH_CLASSES = [(n, c) for n, c in LEAVES if _option_classes(c)]


@pytest.mark.parametrize("name,cmd", PLAIN, ids=[n for n, _ in PLAIN])
def test_every_command_option_is_a_parameter_of_its_api_function_with_the_same_default(name, cmd):
    api = getattr(cmd, "api", None)
    assert api, f"`mvbench {name}` does not say which API function it calls (mvbench.commands.calls)"
    mod, fn = api.split(":")
    func = getattr(importlib.import_module(mod), fn)
    sig = inspect.signature(func)
    for p in cmd.params:
        if p.name in cmd.cli_only:
            continue
        assert p.name in sig.parameters, f"`mvbench {name}` option {p.name!r} is not a parameter of {api}"
        ap = sig.parameters[p.name]
        if p.required:  # a required argument or option has no default to compare
            continue
        default = _click_default(p)
        assert ap.default is not inspect.Parameter.empty, f"{api}: {p.name!r} has no default (the CLI's is {default!r})"
        assert _same_default(default, ap.default), \
            f"`mvbench {name}` --{p.name} defaults to {default!r}, {api} to {ap.default!r}"


@pytest.mark.parametrize("name,cmd", WITH_CLASSES, ids=[n for n, _ in WITH_CLASSES])
def test_every_command_option_is_a_field_of_its_option_classes_with_the_same_flag_and_default(name, cmd):
    """`mvbench eval`: each option is a field of EvalOptions, TrackOptions or Outputs (detection-only
    ones of EvalOptions and Outputs only), with the click option's long flag and default (click's
    None where the field takes None for its own default: --radius, --block), and every field is
    an option of the command."""
    classes = _option_classes(cmd)
    api = cmd.api.split(":")
    assert {"options", "outputs"} <= set(inspect.signature(getattr(importlib.import_module(api[0]), api[1])).parameters)
    owners = {}
    for cls in classes:
        for f in dataclasses.fields(cls):
            owners.setdefault(f.name, []).append((cls, f))
    params = [p for p in cmd.params if p.name not in cmd.cli_only and not isinstance(p, click.Argument)]
    assert {p.name for p in params} == set(owners), \
        f"options without a field: {sorted({p.name for p in params} - set(owners))}, " \
        f"fields without an option: {sorted(set(owners) - {p.name for p in params})}"
    for p in params:
        flag = next(o for o in p.opts if o.startswith("--"))
        default = _click_default(p)
        for cls, f in owners[p.name]:
            assert f.metadata["flag"] == flag, f"{cls.__name__}.{f.name} is {f.metadata['flag']}, the option {flag}"
            same = _same_default(default, f.default) or (default is None and f.metadata["none_is_default"])
            assert same, f"`mvbench {name}` {flag} defaults to {default!r}, {cls.__name__}.{f.name} to {f.default!r}"


@pytest.mark.parametrize("name,cmd", LEAVES, ids=[n for n, _ in LEAVES])
def test_the_click_layer_is_thin(name, cmd):
    lines = inspect.getsourcelines(cmd.callback)[0]
    assert len(lines) <= 40, f"`mvbench {name}`'s click function is {len(lines)} lines; move the logic into its API"


def test_the_readme_names_each_commands_python_function():
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    for name, cmd in LEAVES:
        api = getattr(cmd, "api", "")
        assert f"| `mvbench {name}` | `{api.replace(':', '.')}` |" in readme, \
            f"README.md's Python API table does not say that `mvbench {name}` is {api}"
