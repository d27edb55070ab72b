"""Which score threshold a scored run is judged at, recorded so that it cannot leak from the test split.

A protocol record is ``{"protocol": "fixed"|"validation"|"unknown", "value": t, "val_file":
sha256, "val_frames": [...]}``. A validation threshold is chosen by
:func:`threshold_from_validation`, which takes only the validation inputs: the value cannot
depend on the test file. :func:`scored_report` then scores a test file at that value and adds
AP, mAP, the threshold curve and the (labelled) oracle.
"""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError
from mvbench.datasets.forked import meanwhile
from mvbench.evaluation.scored.nuscenes_ap import THRESHOLDS, nuscenes_of, unit_scale
from mvbench.evaluation.scored.ap import (MAP_RADII, ScoredInput, ThresholdCurve, ap_bootstrap_ci, ap_of,
                                       check_radius, choose_threshold, curve_of, oracle_threshold,
                                       pairs_by_radius, prepare, threshold_curve)

PROTOCOLS = ("fixed", "validation", "unknown")


def protocol_record(protocol: str, value: float | None = None, val_file: str | None = None,
                    val_frames=None) -> dict:
    """The JSON record of a threshold protocol (``val_file``: the validation file's sha256)."""
    if protocol not in PROTOCOLS:
        raise UsageError(f"unknown threshold protocol {protocol!r}", hint="use fixed, validation or unknown")
    if value is not None:
        value = float(value)
        if not np.isfinite(value):
            raise UsageError(f"threshold must be a finite number, got {value!r}")
    if protocol == "unknown":
        if value is not None or val_file is not None or val_frames is not None:
            raise UsageError("an unknown protocol records no threshold, file or frames")
    elif value is None:
        raise UsageError(f"a {protocol} protocol needs a threshold value")
    if protocol == "validation":
        if not val_file or not val_frames:
            raise UsageError("a validation protocol records the validation file's sha256 and its frames")
    elif val_file is not None or val_frames is not None:
        raise UsageError(f"a {protocol} protocol has no validation file or frames")
    frames = None if val_frames is None else sorted(int(f) for f in val_frames)
    return {"protocol": protocol, "value": value, "val_file": val_file, "val_frames": frames}


def threshold_from_validation(val_gt_frame, val_gt_xy, val_pred_frame, val_pred_xy, val_pred_score,
                              val_frames, val_file: str, radius: float = 0.5) -> tuple[dict, ThresholdCurve]:
    """Pick the threshold with the best strict MODA on ``val_frames`` (ties: the higher one).

    Only validation inputs go in, so the value never depends on a test file. Predictions on
    other frames are left out (the curve's ``notes`` say how many). ``val_file`` is the
    validation prediction file's sha256 (``mvbench.fileio.sha256_file``). Returns the protocol
    record and the validation curve.
    """
    frames = sorted({int(f) for f in val_frames}) if val_frames is not None else []
    if not frames:
        raise UsageError("no validation frames given", hint="--val-frames lists them")
    curve = threshold_curve(val_gt_frame, val_gt_xy, val_pred_frame, val_pred_xy, val_pred_score,
                            radius=radius, frames=frames, extra_frames="drop")
    if curve.N_gt == 0:
        raise UsageError(f"no ground truth on the {len(frames)} validation frames",
                         hint="--val-frames must name annotated frames")
    t = choose_threshold(curve)
    if t is None:
        raise UsageError(f"the validation file has no predictions on the {len(frames)} validation frames",
                         hint="is it a prediction file on the validation (train) frames?")
    return protocol_record("validation", t, val_file, frames), curve


def scored_report(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, radius: float = 0.5,
                  frames=None, threshold: float | None = None, validation: dict | None = None,
                  n_boot: int = 0, seed: int = 0, level: float = 95.0, block: int = 1,
                  extra_frames: str = "error", nuscenes_unit: str = "m") -> dict:
    """Everything mvbench reports for one scored test file; see :func:`scored_report_and_curve`."""
    return scored_report_and_curve(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, radius, frames, threshold,
                                   validation, n_boot, seed, level, block, extra_frames, nuscenes_unit)[0]


def scored_report_and_curve(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, radius: float = 0.5,
                            frames=None, threshold: float | None = None, validation: dict | None = None,
                            n_boot: int = 0, seed: int = 0, level: float = 95.0, block: int = 1,
                            extra_frames: str = "error", nuscenes_unit: str = "m") -> tuple[dict, ThresholdCurve]:
    """Everything mvbench reports for one scored test file (metres; percent).

    ``threshold`` (fixed protocol) or ``validation`` (a record from
    :func:`threshold_from_validation`) sets the threshold; with neither, the protocol is
    unknown and every prediction is kept. Keys: ``AP``, ``AP_CI`` (with ``n_boot`` > 0),
    ``AP@<r>`` and ``mAP``, ``threshold`` (the protocol record), ``at_threshold`` (strict
    counts and metrics there), ``oracle``, ``curve`` and ``nuscenes`` (the nuScenes devkit's AP
    at 0.5, 1, 2, 4 ``nuscenes_unit`` and their mean: :mod:`mvbench.evaluation.scored.nuscenes_ap`).
    """
    radius = check_radius(radius)
    unit = unit_scale(nuscenes_unit)
    inp = prepare(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, frames, extra_frames)
    record = _record(threshold, validation, inp)
    ap_radii = sorted({radius, *MAP_RADII})
    nu_radius = max(THRESHOLDS) * unit                   # one candidate query serves AP, mAP and nuScenes
    pairs = pairs_by_radius(inp, [*ap_radii, nu_radius])
    inp.frame_rank                                       # computed once, before the child inherits it
    with meanwhile(nuscenes_of, inp, unit, pairs[nu_radius]) as nuscenes:      # a forked child, if one starts
        aps = {r: ap_of(inp, r, pairs[r]) for r in ap_radii}
        curve = curve_of(inp, radius, pairs[radius])
        out = {"AP": aps[radius].AP}
        if n_boot > 0:
            out["AP_CI"] = ap_bootstrap_ci(aps[radius], n_boot, seed, level, block)
        out.update({f"AP@{r:g}": aps[r].AP for r in MAP_RADII})
        out["mAP"] = float(np.mean([aps[r].AP for r in MAP_RADII]))
        out["threshold"] = record
        kept = curve.point(curve.threshold.size - 1 if curve.threshold.size else None)
        out["at_threshold"] = kept if record["value"] is None else curve.at(record["value"])
        out["oracle"] = oracle_threshold(curve)
        out["curve"] = curve.to_dict()
        out["nuscenes"] = nuscenes.result()
    out["notes"] = list(inp.notes)
    return out, curve


def _record(threshold, validation, inp: ScoredInput) -> dict:
    if threshold is not None and validation is not None:
        raise UsageError("--threshold and --threshold-from exclude each other", hint="give one")
    if threshold is not None:
        return protocol_record("fixed", threshold)
    if validation is None:
        return protocol_record("unknown")
    if not isinstance(validation, dict) or not {"protocol", "value", "val_file", "val_frames"} <= set(validation):
        raise UsageError("validation must be the record threshold_from_validation returns")
    rec = protocol_record(validation["protocol"], validation["value"], validation["val_file"],
                          validation["val_frames"])
    if rec["protocol"] != "validation":
        raise UsageError("the validation record is not a validation protocol")
    overlap = np.intersect1d(np.asarray(rec["val_frames"], np.int64), inp.frames)
    if overlap.size:
        raise UsageError(f"{overlap.size} validation frame(s) are also scored here (first: {int(overlap[0])})",
                         hint="choose the threshold on frames outside the test split")
    return rec
