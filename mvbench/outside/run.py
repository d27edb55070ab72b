"""`mvbench annotate-outside` as a function: check every setting, read, annotate, write."""
from __future__ import annotations

import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from mvbench.datasets.kinds import OUTSIDE_DIR
from mvbench.errors import DataError, OutputExistsError, UsageError
from mvbench.extras import require
from mvbench.fileio import check_outputs, check_readable, check_writable, prepare_dir, sha256_file, write_bytes, write_json
from mvbench.outside.frames import annotate_frames
from mvbench.outside.model import OutsideParams
from mvbench.outside.standing import standing_point_fn
from mvbench.outside.write import (REPORT_NAME, other_layout_paths, output_paths, outside_records, report,
                                   review_path)
from mvbench.views.detections2d import FORMATS, read_detections2d
from mvbench.views.frames import select_frames


def _settings(params, min_views, extent, min_confidence, body_radius, smooth, track_gate, min_score,
              det_format) -> OutsideParams:
    """The run's OutsideParams, after checking every setting a command line can give."""
    if isinstance(smooth, bool) or not isinstance(smooth, (int, np.integer)) or smooth < 0:
        raise UsageError(f"--smooth must be an integer >= 0 frames, got {smooth!r}")
    if isinstance(track_gate, bool) or not isinstance(track_gate, (int, float)) or \
            not math.isfinite(track_gate) or track_gate < 0:
        raise UsageError(f"--track-gate must be a finite number of metres >= 0, got {track_gate!r}")
    if min_score is not None and (isinstance(min_score, bool) or not isinstance(min_score, (int, float))
                                  or math.isnan(min_score)):
        raise UsageError(f"--min-score must be a number, got {min_score!r}")
    if det_format is not None and str(det_format).lower() not in FORMATS:
        raise UsageError(f"unknown detections format {det_format!r}", hint="use " + ", ".join(FORMATS))
    if isinstance(extent, (int, float)) and not isinstance(extent, bool) and math.isinf(extent) and extent > 0:
        extent = None
    if params is not None and not isinstance(params, OutsideParams):
        raise UsageError(f"params must be an OutsideParams, got {type(params).__name__}")
    return replace(params or OutsideParams(), min_views=min_views, extent=extent,
                   min_confidence=min_confidence, body_radius=body_radius)


#: the folders of a dataset that annotate-outside reads (its outputs go beside them)
DATASET_INPUTS = ("annotations_positions", "calibrations", "Image_subsets")


def _targets(ds, frame_list, out, review) -> tuple[Path, dict, list]:
    """(output folder, frame -> outside file, every path the run writes)."""
    out_dir = Path(out) if out is not None else Path(ds.root) / OUTSIDE_DIR
    paths = output_paths(ds, frame_list, out_dir)
    targets = list(paths.values()) + [out_dir / REPORT_NAME]
    if review is not None:
        targets += [review_path(review, p) for p in paths.values()]
    return out_dir, paths, targets


def _replaced(paths: dict, force: bool) -> list[Path]:
    """The other-suffix files of the frames to write (say ``_outside.json`` in metres where the
    dataset's layout is ``_all.json``): refused without ``force``, replaced with it."""
    replaced = []
    for f, found in other_layout_paths(paths).items():
        for o in found:
            if not force:
                raise OutputExistsError(f"holds frame {f}'s outside file in another layout; writing {paths[f].name} "
                                        "would leave two files for one frame", o, hint="pass --force to replace it")
            check_writable(o, force)
            replaced.append(o)
    return replaced


def _check_parents(dirs) -> None:
    """The output folders' parents must exist: a typo is not silently a new tree."""
    for d in dirs:
        if not d.exists() and not d.parent.is_dir():
            raise UsageError(f"the folder {str(d.parent)!r} does not exist", d, hint="create it first")


def _make_dirs(dirs) -> None:
    """Create the output folders (after :func:`_check_parents` passed for all of them)."""
    for d in sorted(dirs):
        try:
            prepare_dir(d)
        except OSError as e:
            raise DataError(f"cannot create the output folder ({e.strerror})", d, hint="pass --out DIR")


def annotate_outside(root, detections, frames=None, out=None, standing_point: str = "bottom", min_views: int = 1,
                     extent: float | None = 100.0, review=None, force: bool = False, tracking: bool = False,
                     track_gate: float = 1.0, det_format: str | None = None, mapping=None,
                     min_score: float | None = None, params: OutsideParams | None = None, kind: str | None = None,
                     smooth: int = 0, min_confidence: float = 0.5, body_radius: float = 0.0) -> dict:
    """Propose annotations of the people outside ROOT's area from 2D detections; returns the report.

    Writes one outside file per processed frame in the dataset's own layout (Wildtrack
    ``<frame>_all.json`` in cm, MultiviewX ``<frame>_outside.json`` in metres; default ``out``:
    ROOT/annotations_positions_outside; ``force`` also replaces a frame's file of the other
    layout there) and ``<out>/mvbench_outside_report.json``; with ``review``
    a contact sheet ``<review>/<frame>.png`` per frame. Every setting and every output path is
    checked first: without ``force`` nothing is written when any output exists. ``extent``: metres
    (``inf`` or None: any distance); ``params``: the other :class:`OutsideParams` (the named
    settings win over it). Numerical warnings stay inside: odd boxes are labelled, not printed.
    """
    from mvbench.datasets import load_dataset
    params = _settings(params, min_views, extent, min_confidence, body_radius, smooth, track_gate, min_score,
                       det_format)
    stand = standing_point_fn(standing_point)
    check_readable(detections, "detections file")
    ds = load_dataset(root, kind=kind)
    dets = read_detections2d(detections, fmt=det_format, mapping=mapping, n_views=ds.n_views,
                             image_offset=ds.image_offset, min_score=min_score)
    frame_list = select_frames(frames, ds.frames)
    if frame_list is None:
        have = set(dets["frame"].astype(int).tolist())
        frame_list = [f for f in ds.frames if f in have]
    out_dir, paths, targets = _targets(ds, frame_list, out, review)
    # refuse before computing or writing anything; the outside files themselves live in ROOT
    check_outputs({"output " + str(t): t for t in targets},
                  {"DETECTIONS": detections, "--mapping": mapping,
                   **{f"ROOT's {d}": Path(ds.root) / d for d in DATASET_INPUTS}}, force, parents=True)
    replaced = _replaced(paths, force)
    dirs = {out_dir} | ({Path(review)} if review is not None else set())
    _check_parents(dirs)
    if review is not None:
        require("mvbench annotate-outside --review", "matplotlib")
    _make_dirs(dirs)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        results = annotate_frames(ds, dets, frame_list, params, stand, tracking, track_gate, smooth)
    unknown = sorted(set(dets["frame"].astype(int)) - set(ds.frames))
    inputs = {"detections": {"path": str(detections), "sha256": sha256_file(detections), "rows": int(len(dets)),
                             "frames_not_annotated": unknown[:20], "n_frames_not_annotated": len(unknown)},
              "standing_point": standing_point, "tracking": bool(tracking or smooth), "track_gate_m": track_gate,
              "smooth_window": int(smooth), "min_score": min_score, "frames": [r.frame for r in results]}
    for r in results:
        write_json(paths[r.frame], outside_records(ds, r), force)
    for o in replaced:  # each written file now stands for its frame
        o.unlink()
    rep = report(ds, results, params, inputs)
    write_json(out_dir / REPORT_NAME, rep, force)
    if review is not None:
        from mvbench.outside.review import review_sheet
        for r in results:
            write_bytes(review_path(review, paths[r.frame]), review_sheet(ds, r), force)
    rep["written"] = {"outside_dir": str(out_dir), "files": len(paths), "review": None if review is None else str(review)}
    return rep


run = annotate_outside  #: the earlier name
