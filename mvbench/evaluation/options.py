"""The options of ``mvbench eval`` as data: frozen dataclasses, one field per option.

:class:`Options` holds what detection and tracking evaluation share, :class:`EvalOptions` adds
the detection-only options and :class:`Outputs` the files a run writes; tracking's own class,
:class:`mvbench.tracking.options.TrackOptions`, sits above (tracking sits above evaluation).
Each field carries its flag, its default and how the recorded command line writes it (field
metadata, :func:`option`), so the canonical line (:meth:`Options.command_line`), the JSON
``settings`` (:meth:`Options.settings`), the leaderboard's rebuilding of a recorded run
(:meth:`Options.from_settings`) and the click layer's test (tests/test_api_is_cli.py) read one
table. Options are checked once, when built, with the command line's messages; the command
line's strings that the API also accepts (--sweep, --origin, --val-frames) are parsed here.
"""
from __future__ import annotations

import math
import shlex
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import ClassVar

from mvbench.errors import UsageError

SPLITS = ("train", "test", "all")


# ---- the command line's strings ---------------------------------------------------------------
def _parse_sweep(text) -> list[float] | None:
    """'START:STOP:STEP' (metres) or one radius -> radii; a list of numbers passes through."""
    if text is None or (not isinstance(text, str) and len(text) == 0) or text == "":
        return None
    if not isinstance(text, str):
        return [float(r) for r in text]
    try:
        parts = [float(v) for v in text.split(":")]
    except ValueError:
        raise UsageError(f"bad --sweep {text!r}", hint="use START:STOP:STEP in metres, e.g. 0.1:1.0:0.1") from None
    if len(parts) == 1:
        return parts
    if len(parts) != 3 or parts[2] <= 0 or parts[0] <= 0 or parts[1] < parts[0]:
        raise UsageError(f"bad --sweep {text!r}", hint="use START:STOP:STEP with 0 < START <= STOP, STEP > 0")
    a, b, s = parts
    n = int(round((b - a) / s + 1e-9)) + 1
    return [round(a + i * s, 10) for i in range(n) if a + i * s <= b + 1e-9]


def _parse_origin(text):
    """'X,Y' (metres) -> (x, y); a pair passes through."""
    if text is None or text == "" or (not isinstance(text, str) and len(text) == 0):
        return None
    if not isinstance(text, str):
        return (float(text[0]), float(text[1]))
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"bad --origin {text!r}", hint="use X,Y in metres, e.g. 10.4,-9.4") from None
    return (x, y)


def _parse_frames(text):
    """--val-frames: 'A,B,C' / 'START:STOP' (inclusive) / a list -> frame numbers and ranges; None stays None."""
    from mvbench.views.frames import check_range

    if text is None:
        return None
    if not isinstance(text, str):
        out = [int(f) for f in text]
    else:
        out = []
        try:
            for part in text.split(","):
                if ":" in part:
                    a, b = (int(v) for v in part.split(":"))
                    check_range(a, b, "--val-frames", part)
                    out.append(("range", a, b))
                elif part.strip():
                    out.append(int(part))
        except ValueError:
            raise UsageError(f"bad --val-frames {text!r}", hint="frame numbers 'A,B,C' or a range 'START:STOP'") from None
    if not out:
        raise UsageError("--val-frames lists no frames")
    return out


# ---- how the recorded command line writes a value -------------------------------------------
def _plain(flag: str, v, default) -> list[str]:
    if v is True:
        return [flag]
    return [f"{flag} {shlex.quote(str(float(v) if isinstance(default, float) else v))}"]


def _mask_flag(flag, v, default) -> list[str]:
    return [flag] if v == "default" else _plain(flag, v, default)


def _joined(sep_one: str, sep: str, num):
    """A list written as the command line's string (a string as given)."""
    def show(flag, v, default):
        if isinstance(v, str):
            return _plain(flag, v, default)
        return [f"{flag} {shlex.quote((sep_one if len(v) == 1 else sep).join(str(num(c)) for c in v))}"]
    return show


def _repeated(flag, v, default) -> list[str]:
    return [f"{flag} {shlex.quote(str(x))}" for x in v]


def whole_number(flag, v, default) -> list[str]:
    return [f"{flag} {int(v)}"]


def option(flag: str, default=None, *, show=_plain, none_is_default: bool = False, many: bool = False,
           after: str | None = None):
    """One option's field: its ``flag``, its ``default`` and how the command line writes it
    (``show``). ``none_is_default``: None (what the click layer passes when the option is left
    out) means the default; ``many``: a repeatable option (a tuple; one value is a tuple of
    one); ``after``: a detection-only output, listed after that option when refused."""
    return field(default=default, metadata={"flag": flag, "show": show, "none_is_default": none_is_default,
                                            "many": many, "after": after})


def with_default(base: type, name: str, default, **meta):
    """The field ``name`` of ``base`` with another default (a subclass's own, e.g. tracking's radius)."""
    f = next(f for f in fields(base) if f.name == name)
    return field(default=default, metadata={**f.metadata, **meta})


def _value(f, v):
    """The value kept for field ``f``: None as the default where that is its meaning, sequences as tuples."""
    if v is None and f.metadata.get("none_is_default"):
        return f.default
    if f.metadata.get("many") and isinstance(v, (str, Path)):
        return (v,)
    if isinstance(v, (list, tuple, range)) or getattr(v, "ndim", 0) > 0:      # lists, numpy arrays
        return tuple(v)
    return v


def unknown_option(name: str, task: str = "mvbench eval") -> UsageError:
    return UsageError(f"{name!r} is not an option of {task}",
                      hint="see mvbench eval --help: Python names use _ for -, e.g. no_check; --json is json_out")


class _Table:
    """An options table built from keywords only: a name that is not a field is refused in one
    line (:meth:`_extra`), the values are kept (:func:`_value`), then checked once (:meth:`_validate`)."""

    def __init__(self, **kw):
        names = {f.name for f in fields(self)}
        self._extra({k: v for k, v in kw.items() if k not in names})
        for f in fields(self):
            object.__setattr__(self, f.name, _value(f, kw.get(f.name, f.default)))
        self._validate()

    def _extra(self, kw: dict) -> None:
        for name in kw:
            raise unknown_option(name)

    def _validate(self) -> None:
        pass


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, init=False)
class Options(_Table):
    """The options detection and tracking evaluation share (keyword-only; values as given: the
    command line's strings or Python values)."""

    dataset: str | None = option("--dataset")
    root: str | None = option("--root")
    gt: str | None = option("--gt")
    gt_format: str = option("--gt-format", "mvdet")
    split: str | None = option("--split")
    format: str = option("--format", "auto")
    compat: str = option("--compat", "strict")
    radius: float = option("--radius", 0.5, none_is_default=True)
    mask: str | None = option("--mask", show=_mask_flag)
    mask_grid: str | None = option("--mask-grid")
    mask_mode: str = option("--mask-mode", "both")
    ci: float = option("--ci", 95.0)
    bootstrap: int = option("--bootstrap", 1000)
    block: int = option("--block", 1, none_is_default=True)
    seed: int = option("--seed", 0)
    allow_extra_frames: bool = option("--allow-extra-frames", False)
    no_check: bool = option("--no-check", False)

    #: the order of the recorded command line (published runs record it); fields not listed
    #: (options added later) follow in field order
    LINE_ORDER: ClassVar[tuple] = ()

    def _check_ci(self) -> None:
        if not (0 < self.ci < 100):
            raise UsageError(f"--ci must be between 0 and 100, got {self.ci}")

    def _check_radius(self) -> None:
        r = self.radius
        if not (isinstance(r, (int, float)) and math.isfinite(r) and r > 0):
            raise UsageError(f"--radius must be a positive number of metres, got {r!r}")

    def _line_order(self) -> list[str]:
        names = [f.name for f in fields(self)]
        return [n for n in self.LINE_ORDER if n in names] + [n for n in names if n not in self.LINE_ORDER]

    def _parts(self, names) -> list[str]:
        """'--flag value' of every option in ``names`` that is given (not None, False or its default)."""
        table = {f.name: f for f in fields(self)}
        out: list[str] = []
        for name in names:
            f, v = table[name], getattr(self, name)
            if v is None or v is False or v == f.default or (f.metadata["many"] and not v):
                continue
            out += f.metadata["show"](f.metadata["flag"], v, f.default)
        return out

    def command_line(self, preds) -> str:
        """The canonical ``mvbench eval PRED... --options`` line: the options given, in --help order."""
        return " ".join(["mvbench", "eval", *(shlex.quote(str(p)) for p in preds), *self._parts(self._line_order())])

    def _shared_settings(self) -> dict:
        return {"dataset": self.dataset, "root": str(self.root) if self.root else None, "split": self.split,
                "compat": self.compat, "radius": float(self.radius), "mask": self.mask,
                "mask_mode": self.mask_mode if self.mask is not None else None, "mask_grid": self.mask_grid,
                "ci": float(self.ci), "bootstrap": int(self.bootstrap), "seed": int(self.seed),
                "format": self.format}


@dataclass(frozen=True, init=False)
class EvalOptions(Options):
    """The options of ``mvbench eval`` on detection files: the shared ones and the detection-only
    ones (layout, sweep, scored files). Built once, checked once: an unknown name, a bad
    --origin/--sweep/--val-frames string, a number out of range or options that exclude each
    other fail with the command line's one-line message."""

    axes: str | None = option("--axes")
    unit: str | None = option("--unit")
    frames: str | None = option("--frames")
    origin: str | tuple | None = option("--origin", show=_joined(",", ",", float))
    sweep: str | tuple | None = option("--sweep", show=_joined(":", ",", float))
    plot_frame: int | None = option("--plot-frame")
    score_column: int | None = option("--score-column")
    threshold: float | None = option("--threshold")
    threshold_from: tuple = option("--threshold-from", (), show=_repeated, many=True)
    val_frames: str | tuple | None = option("--val-frames", show=_joined(",", ",", int))
    nuscenes_unit: str = option("--nuscenes-unit", "m")
    cameras: str | None = option("--cameras")
    gt_visible_in: int | None = option("--gt-visible-in")
    by_views: bool = option("--by-views", False)

    LINE_ORDER = ("dataset", "root", "gt", "gt_format", "split", "format", "axes", "unit", "frames", "origin",
                  "compat", "radius", "mask", "mask_grid", "mask_mode", "ci", "bootstrap", "block", "seed",
                  "plot_frame", "sweep", "allow_extra_frames", "no_check", "score_column", "threshold",
                  "threshold_from", "val_frames", "nuscenes_unit", "cameras", "gt_visible_in", "by_views")

    def _extra(self, kw: dict) -> None:
        if kw.get("track"):          # tracking sits above evaluation: it cannot hand over
            raise _tracks_elsewhere()
        for name in kw:
            if name != "track":
                raise unknown_option(name)

    def _validate(self) -> None:
        from mvbench.bounds import check_block, check_resamples, check_seed

        if self.compat == "motmetrics":
            raise _tracks_elsewhere()
        object.__setattr__(self, "_origin_xy", _parse_origin(self.origin))
        object.__setattr__(self, "_radii", _parse_sweep(self.sweep))
        self._check_ci()
        check_resamples(self.bootstrap)
        check_seed(self.seed)
        check_block(self.block)
        self._check_radius()
        self._check_scored()
        self._check_views()

    def _check_views(self) -> None:
        """--cameras / --gt-visible-in / --by-views on their own (the camera list against the
        dataset's cameras is checked by the run, which has them)."""
        k = self.gt_visible_in
        if k is not None:
            if isinstance(k, bool) or not isinstance(k, int) or k < 1:
                raise UsageError(f"--gt-visible-in must be a whole number of cameras >= 1, got {k!r}")
            if self.compat != "strict":
                raise UsageError(f"--gt-visible-in is not defined for --compat {self.compat}",
                                 hint="the reference evaluators have no ignored people; use --compat strict")
        if self.by_views and self.compat != "strict":
            raise UsageError(f"--by-views needs --compat strict (got {self.compat})",
                             hint="its recall per camera count uses strict matching")
        if self.cameras is not None and k is None and not self.by_views:
            raise UsageError("--cameras on mvbench eval needs --gt-visible-in K or --by-views",
                             hint="scoring itself never drops people: --gt-visible-in K ignores those seen by "
                                  "fewer than K of the cameras")

    def _check_scored(self) -> None:
        """The scored options on their own (the validation files are read by the run)."""
        if self.nuscenes_unit != "m":       # the default is a unit (no need to import the nuScenes block)
            from mvbench.evaluation.scored.nuscenes_ap import unit_scale
            unit_scale(self.nuscenes_unit)
        t = self.threshold
        if t is not None:
            try:
                t = float(t)
            except (TypeError, ValueError):
                raise UsageError(f"bad --threshold {t!r}", hint="a score, e.g. 0.5") from None
            if not math.isfinite(t):
                raise UsageError(f"--threshold must be a finite number, got {t!r}")
            if self.threshold_from:
                raise UsageError("--threshold and --threshold-from exclude each other", hint="give one")
        object.__setattr__(self, "_threshold", t)
        if self.val_frames is not None and not self.threshold_from:
            raise UsageError("--val-frames needs --threshold-from", hint="the validation frames are those of its file")
        object.__setattr__(self, "_val_frames", _parse_frames(self.val_frames))
        if (t is not None or self.threshold_from) and not self.scores_usable:
            raise UsageError(SCORES_NEED_STRICT, hint=SCORES_NEED_STRICT_HINT)

    @property
    def scores_usable(self) -> bool:
        """Whether the threshold curve is defined: strict matching and no don't-care region."""
        return self.compat == "strict" and not (self.mask is not None and self.mask_mode == "ignore")

    # parsed values (the fields keep what was given)
    @property
    def origin_xy(self) -> tuple[float, float] | None:
        return self._origin_xy

    @property
    def radii(self) -> list[float] | None:
        return self._radii

    @property
    def threshold_value(self) -> float | None:
        return self._threshold

    @property
    def val_frame_items(self) -> list | None:
        """--val-frames parsed: frame numbers and ('range', a, b) items."""
        return self._val_frames

    @property
    def camera_counts(self) -> str | None:
        """The camera list whose per-person counts the run needs ('' = every camera), or None
        when neither --gt-visible-in nor --by-views asks for them."""
        return (self.cameras or "") if (self.gt_visible_in is not None or self.by_views) else None

    @property
    def layout(self) -> dict:
        """The keywords of :func:`mvbench.evaluation.files.layouts.resolve_layout` these options give."""
        return dict(axes=self.axes, unit=self.unit, frames=self.frames, origin=self.origin_xy,
                    score_column=self.score_column)

    def settings(self) -> dict:
        """The option part of the JSON document's ``settings``, as documents write it (the run
        replaces dataset, split and mask by what it resolved and adds what it measured)."""
        s = {**self._shared_settings(), "block": int(self.block),
             "gt_format": self.gt_format if self.gt else None, "axes": self.axes, "unit": self.unit,
             "frames": self.frames, "origin": list(self.origin_xy) if self.origin_xy else None,
             "allow_extra_frames": bool(self.allow_extra_frames), "check": not self.no_check,
             "sweep": [float(r) for r in self.radii] if self.radii else None}
        if self.score_column is not None:
            s["score_column"] = int(self.score_column)
        if self.nuscenes_unit != "m":
            s["nuscenes_unit"] = self.nuscenes_unit
        if self.cameras is not None:
            s["cameras"] = str(self.cameras)
        if self.gt_visible_in is not None:
            s["gt_visible_in"] = int(self.gt_visible_in)
        if self.by_views:
            s["by_views"] = True
        if self.threshold is not None or self.threshold_from:
            s["threshold"] = self.threshold_value
            s["threshold_from"] = dict(_named(p) for p in self.threshold_from) or None
            s["val_frames"] = (list(self.val_frames) if isinstance(self.val_frames, tuple) else self.val_frames)
        return s

    @classmethod
    def from_settings(cls, settings: dict, gt: dict | None = None) -> EvalOptions:
        """The options a recorded ``settings`` object gives (``gt``: the document's ``gt`` object,
        which holds the GT file's path, or the dataset folder when the settings name none).
        Settings record the split the run scored: a strict run's split name is kept."""
        s, gt = settings, gt or {}
        kw = {k: s[k] for k in ("dataset", "compat", "radius", "mask_grid", "ci", "bootstrap", "seed", "block",
                                "gt_format", "axes", "unit", "frames", "score_column", "threshold", "nuscenes_unit",
                                "cameras", "gt_visible_in")
              if s.get(k) is not None}
        kw.update(split=s.get("split") if s.get("split") in SPLITS else None, format=s.get("format") or "auto",
                  mask_mode=s.get("mask_mode") or "both")
        if isinstance(s.get("mask"), str) and s["mask"]:
            kw["mask"] = s["mask"]
        kw["origin"] = tuple(s["origin"]) if s.get("origin") else None
        kw["sweep"] = tuple(s["sweep"]) if s.get("sweep") else None
        kw["allow_extra_frames"] = bool(s.get("allow_extra_frames", False))
        kw["by_views"] = bool(s.get("by_views", False))
        kw["no_check"] = not bool(s.get("check", True))
        if s.get("threshold_from"):
            kw["threshold_from"] = tuple((f"{n}=" if n else "") + p for n, p in s["threshold_from"].items())
            vf = s.get("val_frames")
            kw["val_frames"] = vf if isinstance(vf, (list, str)) else None
        root = s.get("root") or (gt.get("root") if "path" not in gt and not s.get("dataset") else None)
        if root:
            kw["root"] = root
        if isinstance(gt.get("path"), str):
            kw["gt"] = gt["path"]
        return cls(**kw)


def _named(item) -> tuple[str, str]:
    """'[NAME=]PATH' -> (NAME or '', PATH) as the settings record a validation file."""
    s = str(item)
    return tuple(s.split("=", 1)) if "=" in s else ("", s)


SCORES_NEED_STRICT = "--threshold, --threshold-from and --plot-curves need --compat strict without --mask-mode ignore"
SCORES_NEED_STRICT_HINT = "the threshold curve has strict mode's matching and no don't-care region"


def _tracks_elsewhere() -> UsageError:
    return UsageError("track files are scored by mvbench.tracking.eval_files.evaluate_tracks",
                      hint="or mvbench eval --track")


@dataclass(frozen=True, init=False)
class Outputs(_Table):
    """The files an evaluation writes (``-`` = standard output), checked by the run against its
    inputs before anything is read; ``force`` replaces existing files."""

    json_out: str | None = option("--json")
    csv_out: str | None = option("--csv")
    per_frame: str | None = option("--per-frame")
    plot: str | None = option("--plot")
    plot_curves: str | None = option("--plot-curves", after="val_frames")
    plot_views: str | None = option("--plot-views", after="by_views")
    force: bool = option("--force", False)

    def paths(self) -> dict:
        """{flag: path} of every output (None where not asked for)."""
        return {f.metadata["flag"]: getattr(self, f.name) for f in fields(self) if f.name != "force"}


def build(cls: type, given, kw: dict):
    """``given`` (an instance, or None) with the keyword options ``kw`` applied: a new, checked instance."""
    if given is None:
        return cls(**kw)
    if not isinstance(given, cls):
        raise UsageError(f"expected {cls.__name__}, got {type(given).__name__}")
    if not kw:
        return given
    return cls(**{**{f.name: getattr(given, f.name) for f in fields(given)}, **kw})


def eval_arguments(options: EvalOptions | None, outputs: Outputs | None, kw: dict) -> tuple[EvalOptions, Outputs]:
    """The (options, outputs) of :func:`mvbench.evaluation.run.evaluate_files`: the keyword form
    (the command line's option names) builds them, or changes those given."""
    outs = {f.name for f in fields(Outputs)}
    return (build(EvalOptions, options, {k: v for k, v in kw.items() if k not in outs}),
            build(Outputs, outputs, {k: v for k, v in kw.items() if k in outs}))
