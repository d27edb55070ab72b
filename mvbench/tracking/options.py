"""The options of ``mvbench eval --track`` as data: :class:`TrackOptions`, the shared options of
:mod:`mvbench.evaluation.options` with tracking's defaults and checks.

Detection-only options (``--axes``, ``--sweep``, the scored-file options, ``--plot-curves`` ...)
are not fields: given, they are refused in one line naming their flags, as the command refuses
them; left at their defaults (what the click layer passes) they are ignored.
"""
from __future__ import annotations

import shlex
from dataclasses import dataclass, fields

from mvbench.errors import UsageError
from mvbench.evaluation.options import (SPLITS, EvalOptions, Options, Outputs, unknown_option, whole_number, build,
                                        with_default)
from mvbench.tracking.files import FORMATS
from mvbench.tracking.metrics import DEFAULT_RADIUS

#: ``--compat`` with ``--track``: mvbench's definition, or EarlyBird's / TrackTacular's mot_bev.py
COMPAT_MODES = ("strict", "motmetrics")
#: the split a dataset's GT tracks are scored on when none is given
DEFAULT_SPLIT = "test"


def gt_track_format(gt_format) -> str:
    """The layout a GT track file is read with: the detection default 'mvdet' (and None) is 'auto'."""
    return "auto" if gt_format in (None, "mvdet") else gt_format


def detection_only() -> list[str]:
    """Names of the options and outputs only detection files have, in the order a refusal lists
    them (a detection-only output after the option it names in ``after``)."""
    shared = {f.name for f in fields(Options)}
    names = [f.name for f in fields(EvalOptions) if f.name not in shared]
    for f in fields(Outputs):
        if f.metadata.get("after"):
            names.insert(names.index(f.metadata["after"]) + 1, f.name)
    return names


def _detection_field(name: str):
    return next(f for cls in (EvalOptions, Outputs) for f in fields(cls) if f.name == name)


def refuse_detection_only(given: dict) -> None:
    """UsageError naming every detection-only option of ``given`` that is set (not its default)."""
    set_ = [_detection_field(k) for k in detection_only() if k in given]
    set_ = [f for f in set_ if given[f.name] not in (f.default, None, (), [], "")]
    if set_:
        flags = ", ".join(f.metadata["flag"] for f in set_)
        raise UsageError(f"{flags}: only for detection files, not with --track",
                         hint="track files have fixed layouts: --format " + "|".join(FORMATS))


@dataclass(frozen=True, init=False)
class TrackOptions(Options):
    """The options of ``mvbench eval --track``: radius 1.0 m (the field's tracking gate), block
    None (the tracking statistics' own), ``gt_format`` 'mvdet' (the detection default) read as
    auto, ``compat`` strict or motmetrics. Checked once, when built, with the command's messages."""

    radius: float = with_default(Options, "radius", DEFAULT_RADIUS)
    block: int | None = with_default(Options, "block", None, show=whole_number)     # the line writes it whole

    def _extra(self, kw: dict) -> None:
        if "track" in kw and not kw["track"]:
            raise UsageError("evaluate_tracks scores track files: for detections call "
                             "mvbench.evaluation.run.evaluate_files")
        known = set(detection_only()) | {"track"}
        for name in kw:
            if name not in known:
                raise unknown_option(name, "mvbench eval --track")
        refuse_detection_only(kw)

    def _validate(self) -> None:
        from mvbench.bounds import MAX_TRACK_BOOTSTRAP, check_block, check_resamples, check_seed

        if self.compat not in COMPAT_MODES:
            raise UsageError(f"--compat {self.compat} is a detection mode; with --track use strict or motmetrics")
        self._check_radius()
        if self.compat == "motmetrics" and float(self.radius) != DEFAULT_RADIUS:
            raise UsageError("--compat motmetrics uses mot_bev.py's own 1 m gate: leave --radius out")
        self._check_ci()
        check_resamples(self.bootstrap, most=MAX_TRACK_BOOTSTRAP)
        check_seed(self.seed)
        if self.block is not None:
            check_block(self.block)
        if self.mask_mode == "ignore":
            raise UsageError("--mask-mode ignore (GT outside as don't-care) is not defined for tracks",
                             hint="use --mask-mode both or pred-only")
        if (self.format or "auto").lower() not in FORMATS:
            raise UsageError(f"unknown track format {self.format!r}", hint="use --format " + "|".join(FORMATS))

    def effective(self, name: str):
        """The value ``name`` is scored with: ``gt_format`` 'mvdet' is read as auto, ``block``
        None is the tracking statistics' own, ``split`` None (without a GT file) the test split."""
        v = getattr(self, name)
        if name == "gt_format":
            return gt_track_format(v)
        if name == "block" and v is None:
            from mvbench.tracking.statistics import DEFAULT_BLOCK
            return DEFAULT_BLOCK
        if name == "split" and v is None and self.gt is None:
            return DEFAULT_SPLIT
        return v

    def command_line(self, preds) -> str:
        """The canonical ``mvbench eval PRED... --options --track`` line: the shared options in
        their order, then ``--radius`` and ``--block`` (whose tracking defaults are tracking's own)."""
        names = [n for n in self._line_order() if n not in ("radius", "block")]
        return " ".join(["mvbench", "eval", *(shlex.quote(str(p)) for p in preds), *self._parts(names),
                         *self._parts(["radius", "block"]), "--track"])

    def settings(self) -> dict:
        """The option part of the tracking document's ``settings`` (the run replaces dataset,
        split and mask by what it resolved and adds the bootstrap's own)."""
        return {"track": True, "gt_jumps": "split" if self.compat == "strict" else "keep", **self._shared_settings(),
                "block": self.block, "gt_format": self.effective("gt_format") if self.gt else None}

    @classmethod
    def from_settings(cls, settings: dict, gt: dict | None = None) -> TrackOptions:
        """The options a recorded tracking ``settings`` object gives (``gt``: the document's ``gt``
        object, which holds a GT file's path). With a dataset folder (``root``) the dataset is the
        folder's; a GT file scored on every frame records no split name."""
        s, gt = settings, gt or {}
        kw = {k: s[k] for k in ("split", "radius", "format", "bootstrap", "seed", "block", "ci", "mask_grid")
              if s.get(k) is not None}
        kw.update(compat=s.get("compat") or "strict", mask_mode=s.get("mask_mode") or "both")
        if isinstance(s.get("mask"), str) and s["mask"]:
            kw["mask"] = s["mask"]
        if s.get("root"):
            kw["root"] = s["root"]
        else:
            kw["dataset"] = s.get("dataset")
        if isinstance(gt.get("path"), str):
            kw.update(gt=gt["path"], gt_format=s.get("gt_format") or "auto", dataset=s.get("dataset"))
            if kw.get("split") not in SPLITS:
                kw.pop("split", None)            # scored every frame of the GT file
        return cls(**kw)


def track_arguments(options: TrackOptions | None, outputs: Outputs | None, kw: dict) -> tuple[TrackOptions, Outputs]:
    """The (options, outputs) of :func:`mvbench.tracking.eval_files.evaluate_tracks`: the keyword
    form (the command line's option names) builds them, or changes those given; detection-only
    options and outputs are refused together, in one line."""
    track_outputs = {f.name for f in fields(Outputs) if not f.metadata.get("after")}
    out_kw = {k: v for k, v in kw.items() if k in track_outputs}
    options = build(TrackOptions, options, {k: v for k, v in kw.items() if k not in track_outputs})
    outputs = build(Outputs, outputs, out_kw)
    refuse_detection_only({f.name: getattr(outputs, f.name) for f in fields(Outputs) if f.metadata.get("after")})
    return options, outputs
