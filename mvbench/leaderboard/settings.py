"""The settings an eval result may record, each with the type and values ``mvbench eval`` writes.

A result's ``settings`` drive its re-evaluation (:mod:`mvbench.leaderboard.reeval`), so a value
of the wrong type or out of range is refused here, naming the field, before anything runs:
``add`` and every loader call :func:`check_settings` (detection) or :func:`check_track_settings`.
"""
from __future__ import annotations

import math
from typing import Any, Callable

from mvbench.errors import FormatError

_NUM = (int, float)


def _is_num(v) -> bool:
    return isinstance(v, _NUM) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _text(v) -> bool:
    return isinstance(v, str)


def _opt(test: Callable[[Any], bool]) -> Callable[[Any], bool]:
    return lambda v: v is None or test(v)


def _int_at_least(lo: int) -> Callable[[Any], bool]:
    return lambda v: _is_int(v) and v >= lo


def _numbers(n: int | None = None) -> Callable[[Any], bool]:
    return lambda v: (isinstance(v, list) and bool(v) and (n is None or len(v) == n)
                      and all(_is_num(x) for x in v))


def _val_frames(v) -> bool:
    ints = lambda xs: isinstance(xs, list) and all(_is_int(x) for x in xs)   # noqa: E731
    return v is None or ints(v) or (isinstance(v, dict) and all(_text(k) and ints(x) for k, x in v.items()))


def _format_name(v) -> bool:
    """A layout ``mvbench eval --format`` accepts (a preset, an alias or auto)."""
    from mvbench.evaluation.files.layouts import ALIASES, PRESETS
    return isinstance(v, str) and (v.lower() == "auto" or v.lower() in PRESETS or v.lower() in ALIASES)


#: the most bootstrap resamples a published run may ask its re-evaluation for
MAX_RESAMPLES = 100_000


def _named_paths(v) -> bool:
    return v is None or (isinstance(v, dict) and bool(v) and all(_text(k) and _text(p) and p for k, p in v.items()))


#: setting -> (test, what it should be); a setting not listed is refused by the re-evaluation's comparison
DETECTION = {
    "dataset": (_opt(_text), "a dataset name or null"),
    "root": (_opt(_text), "a folder or null"),
    "split": (_text, "text"),
    "compat": (_text, "a mode name"),
    "radius": (lambda v: _is_num(v) and v > 0, "a positive number of metres"),
    "mask": (_opt(_text), "a mask file or null"),
    "mask_mode": (_opt(lambda v: v in ("both", "pred-only", "ignore")), "both, pred-only, ignore or null"),
    "mask_grid": (_opt(_text), "a grid name or null"),
    "ci": (lambda v: _is_num(v) and 0 < v < 100, "a confidence level between 0 and 100"),
    "bootstrap": (lambda v: _int_at_least(0)(v) and v <= MAX_RESAMPLES, f"an integer from 0 to {MAX_RESAMPLES}"),
    "block": (_int_at_least(1), "an integer >= 1"),
    "seed": (_int_at_least(0), "an integer >= 0"),
    "format": (_opt(_format_name), "a --format name or null"),
    "gt_format": (_opt(_format_name), "a --format name or null"),
    "axes": (_opt(lambda v: v in ("xy", "yx")), "xy, yx or null"),
    "unit": (_opt(_text), "a unit or null"),
    "frames": (_opt(lambda v: v in ("as-is", "split-index", "split-offset")), "as-is, split-index, split-offset or null"),
    "origin": (_opt(_numbers(2)), "[x, y] in metres or null"),
    "cameras": (_opt(_text), "a --cameras list or null"),
    "gt_visible_in": (_opt(_int_at_least(1)), "an integer >= 1 or null"),
    "by_views": (lambda v: isinstance(v, bool), "true or false"),
    "allow_extra_frames": (lambda v: isinstance(v, bool), "true or false"),
    "check": (lambda v: isinstance(v, bool), "true or false"),
    "sweep": (_opt(_numbers()), "a list of radii or null"),
    "frames_scored": (lambda v: _int_at_least(0)(v) or _text(v), "a count or text"),
    "score_column": (_opt(_int_at_least(0)), "a column number or null"),
    "threshold": (_opt(_is_num), "a score or null"),
    "threshold_protocol": (_opt(_text), "fixed, validation or null"),
    "threshold_from": (_named_paths, "{name: validation file} or null"),
    "val_frames": (_val_frames, "a list of frames or null"),
    "collection": (lambda v: isinstance(v, bool), "true (scored on a collection) or false"),
}

TRACKING = {
    "dataset": (_opt(_text), "a dataset name or null"),
    "root": (_opt(_text), "a folder or null"),
    "split": (_text, "text"),
    "radius": (lambda v: _is_num(v) and v > 0, "a positive number of metres"),
    "gt_jumps": (lambda v: v in ("split", "keep"), "split or keep"),
    "format": (_opt(_text), "a format name or null"),
    "gt_format": (_opt(_text), "a format name or null"),
    "bootstrap": (lambda v: _int_at_least(0)(v) and v <= MAX_RESAMPLES, f"an integer from 0 to {MAX_RESAMPLES}"),
    "seed": (_int_at_least(0), "an integer >= 0"),
    "block": (_opt(_int_at_least(1)), "an integer >= 1 or null (no bootstrap)"),
    "ci": (lambda v: _is_num(v) and 0 < v < 100, "a confidence level between 0 and 100"),
    "hota": (_opt(_text), "a HOTA mode or null"),
    "circular": (_opt(lambda v: isinstance(v, bool)), "true, false or null"),
}


def _check(settings: dict, table: dict, path) -> None:
    for key, (ok, what) in table.items():
        if key in settings and not ok(settings[key]):
            raise FormatError(f"field 'settings.{key}' should be {what}, found {settings[key]!r:.60}", path,
                              hint="write results with `mvbench eval --json OUT`")


def check_settings(settings: dict, path) -> None:
    """FormatError naming the first detection setting of the wrong type or value (``mask_grid`` only
    with a ``mask``: it would show in the command line and change nothing)."""
    _check(settings, DETECTION, path)
    if settings.get("mask_grid") is not None and not settings.get("mask"):
        raise FormatError("field 'settings.mask_grid' is set without a mask", path,
                          hint="write results with `mvbench eval --json OUT`")


def check_track_settings(settings: dict, path) -> None:
    """FormatError naming the first tracking setting of the wrong type or value."""
    _check(settings, TRACKING, path)
