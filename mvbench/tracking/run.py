"""``mvbench track``: detection file in, track file out, through the reference tracker."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mvbench.errors import UsageError

OUT_FORMATS = ("csv", "json", "earlybird", "tracktacular")


def _dataset(dataset, root):
    """(kind, grid) from --root (a dataset folder) or --dataset (a kind name; no folder needed)."""
    from mvbench.datasets.kinds import grid_for

    if root is not None:
        from mvbench.datasets import load_dataset
        kind = dataset.lower() if dataset and dataset.lower() in ("wildtrack", "wildtrack+", "multiviewx",
                                                                   "multiviewx+") else None
        ds = load_dataset(Path(root), kind=kind)
        return ds.kind, ds.grid
    if dataset is not None:
        return dataset.lower(), grid_for(dataset)
    return None, None


def _out_format(out, out_format):
    if out_format is None:
        return "json" if str(out).lower().endswith(".json") else "csv"
    f = out_format.lower()
    if f not in OUT_FORMATS:
        raise UsageError(f"unknown track format {out_format!r}", hint="use " + ", ".join(OUT_FORMATS))
    return f


def _in_metres(path, format) -> bool:
    """True for the metre layouts (CSV, mvbench JSON), named or found as ``mvbench eval`` finds
    them (.json; .csv or a first line starting with 'frame'); every other layout is in cells."""
    from mvbench.fileio import read_text

    f = (format or "auto").lower()
    if f != "auto":
        return f in ("csv", "json")
    if str(path).lower().endswith((".json", ".csv")):
        return True
    first = next((ln.strip() for ln in read_text(path, "detection file").splitlines() if ln.strip()), "")
    return first.lower().startswith("frame") or first.startswith("{")


def track_file(detections, out=None, dataset=None, root=None, format="auto", out_format=None, fps=None,
               gate=1.0, min_hits=2, max_missed=2, score_threshold=None, force=False) -> dict:
    """Track a detection file (any format ``mvbench eval`` reads) and write the tracks.

    ``fps`` defaults to the dataset kind's frame rate (Wildtrack 10, MultiviewX 2). Returns a
    summary: rows, tracks, frames, the output path and format, and the tracker settings.
    """
    from mvbench import read_detections
    from mvbench.fileio import check_outputs
    from mvbench.tracking.files import write_tracks
    from mvbench.tracking.tracker import FRAME_RATES, track

    if out is None:
        raise UsageError("no output: pass out= (--out TRACKS)")
    fmt = _out_format(out, out_format)
    check_outputs({"--out": out}, {"DETECTIONS": detections, "--root": root}, force)
    kind, grid = _dataset(dataset, root)
    if fps is None:
        if kind is None:
            raise UsageError("the tracker needs the frame rate: pass --fps, --dataset or --root")
        if kind.rstrip("+") not in FRAME_RATES:
            raise UsageError(f"no known frame rate for dataset kind {kind!r}: pass --fps")
        fps = FRAME_RATES[kind.rstrip("+")]
    if fmt in ("earlybird", "tracktacular") and grid is None:
        raise UsageError(f"--out-format {fmt} writes grid cells: pass --dataset or --root")
    if grid is None and not _in_metres(detections, format):
        raise UsageError("detections in grid cells need the grid: pass --dataset or --root", detections,
                         hint="or give a CSV/JSON file in metres")
    det = read_detections(detections, format, grid=grid)
    tracks = track(det, fps=fps, gate=gate, min_hits=min_hits, max_missed=max_missed,
                   score_threshold=score_threshold)
    write_tracks(tracks, out, fmt, grid=grid, force=force)
    return {"out": str(out), "format": fmt, "rows": int(len(tracks)), "tracks": int(tracks["id"].nunique()),
            "frames": int(tracks["frame"].nunique()), "detections": int(len(det)),
            "settings": {"fps": float(fps), "gate_m": float(gate), "min_hits": int(min_hits),
                         "max_missed": int(max_missed), "score_threshold": score_threshold}}


def _is_tracktacular(path, format) -> bool:
    from mvbench.fileio import read_text
    from mvbench.tracking.files import sniff

    f = (format or "auto").lower()
    return f == "tracktacular" or (f == "auto" and sniff(path, read_text(path, "track file")) == "tracktacular")


def score_track_file(pred, dataset=None, root=None, gt=None, split="test", format="auto", gt_format="auto",
                     radius=1.0, compat=None, gt_jumps="split") -> dict:
    """Score one track file against a dataset's GT tracks (or a GT track file): the core that
    ``mvbench eval --track`` will wrap (not wired yet).

    ``gt_jumps``: 'split' (default: ids split at steps faster than 6 m/s, see
    :mod:`mvbench.tracking.gt`) or 'keep'. ``compat='motmetrics'``: EarlyBird's / TrackTacular's
    ``mot_bev.py`` numbers instead (GT frames only, file order, 1 m gate, GT as-is; needs the
    grid); a TrackTacular prediction file with a GT file gives every sequence and ``OVERALL``.
    Returns {"metrics", "counts", "radius", "frames", "gt_changes", "pred_rows_outside_frames"
    (prediction rows of frames outside the split: not scored)} or, with compat, {"compat",
    "summary"[, "sequences"]}.
    """
    from mvbench.tracking.compat import mot_bev_compat
    from mvbench.tracking.files import read_tracks
    from mvbench.tracking.gt import split_jumps
    from mvbench.tracking.metrics import score_tracks
    from mvbench.tracking.tracker import FRAME_RATES

    if gt_jumps not in ("split", "keep"):
        raise UsageError(f"gt_jumps must be 'split' or 'keep', not {gt_jumps!r}")
    if compat not in (None, "motmetrics"):
        raise UsageError(f"unknown compat mode {compat!r}", hint="use motmetrics")
    kind, grid = _dataset(dataset, root)
    keep = compat is not None
    if keep and gt is not None and _is_tracktacular(pred, format):
        from mvbench.tracking.compat import tracktacular_compat
        from mvbench.tracking.files import read_sequences
        if grid is None:
            raise UsageError("compat='motmetrics' works on grid cells: pass dataset= or root=")
        per = tracktacular_compat(read_sequences(gt, grid), read_sequences(pred, grid), grid)
        return {"compat": compat, "summary": per.pop("OVERALL"), "sequences": per, "gt_changes": []}
    p = read_tracks(pred, format, grid=grid, keep_order=keep)
    frames = None
    if gt is not None:
        from mvbench.tracking.checks import check_gt_rows
        g = read_tracks(gt, gt_format, grid=grid, keep_order=keep)
        check_gt_rows(g, gt)
    elif root is not None or dataset is not None:
        from mvbench.datasets import find_dataset_root, load_dataset
        ds = load_dataset(find_dataset_root(dataset, root) if dataset else Path(root), kind=kind)
        g = ds.ground_truth("all" if keep else split)
        frames = None if keep else ds.split(split)
    else:
        raise UsageError("no ground truth: pass dataset=, root= or gt=")
    changes = []
    if gt_jumps == "split" and not keep and kind is not None and kind.rstrip("+") in FRAME_RATES:
        g, rep = split_jumps(g, FRAME_RATES[kind.rstrip("+")])
        changes = rep.to_dict("records")
    if keep:
        if grid is None:
            raise UsageError("compat='motmetrics' works on grid cells: pass dataset= or root=")
        return {"compat": compat, "summary": mot_bev_compat(g, p, grid), "gt_changes": changes}
    s = score_tracks(g, p, radius, frames)
    outside = int((~np.isin(np.asarray(p["frame"]), s.frames)).sum())
    return {"metrics": s.metrics, "counts": s.counts, "radius": s.radius,
            "frames": [int(f) for f in s.frames], "gt_changes": changes,
            "pred_rows_outside_frames": outside}
