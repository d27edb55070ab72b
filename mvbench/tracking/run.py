"""``mvbench track``: detection file in, track file out, through the reference tracker."""
from __future__ import annotations

from pathlib import Path

from mvbench.errors import UsageError

OUT_FORMATS = ("csv", "json", "earlybird", "tracktacular")


def kind_grid_rate(dataset, root):
    """(kind, grid, frame rate) from --root (a dataset folder: its own grid and rate, from its
    config.json where it has one) or --dataset (a kind name, no folder: the kind's); Nones without."""
    if root is None and dataset is None:
        return None, None, None
    from mvbench.datasets.kinds import KINDS, get_kind, grid_for

    if root is not None:
        from mvbench.datasets import load_dataset
        kind = dataset.lower() if dataset and dataset.lower() in KINDS else None
        ds = load_dataset(Path(root), kind=kind)
        return ds.kind, ds.grid, ds.frame_rate
    return dataset.lower(), grid_for(dataset), get_kind(dataset).frame_rate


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

    ``fps`` defaults to the dataset's frame rate (``--root``: its config.json's ``frame_rate``, else
    its kind's; Wildtrack 10, MultiviewX 2); a ``--root`` folder's grid converts cells. Returns a
    summary: rows, tracks, frames, the output path and format, and the tracker settings.
    """
    from mvbench import read_detections
    from mvbench.fileio import check_outputs
    from mvbench.tracking.files import write_tracks
    from mvbench.tracking.tracker import track

    if out is None:
        raise UsageError("no output: pass out= (--out TRACKS)")
    fmt = _out_format(out, out_format)
    check_outputs({"--out": out}, {"DETECTIONS": detections, "--root": root}, force)
    kind, grid, rate = kind_grid_rate(dataset, root)
    if fps is None:
        if kind is None:
            raise UsageError("the tracker needs the frame rate: pass --fps, --dataset or --root")
        fps = rate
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
