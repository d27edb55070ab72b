"""The tracking evaluation document: several track files against one GT, with the bootstrap.

:func:`track_eval` is what the tracking leaderboard re-runs to verify a run (``mvbench eval
--track --json`` writes :mod:`mvbench.tracking.eval_files`' document, with the same numbers and
the same ``gt.sha256``; ``leaderboard add`` takes either). Shape (stable)::

    {"mvbench_version", "task": "tracking", "command",
     "settings": {"dataset", "root", "split", "radius", "gt_jumps", "format", "gt_format",
                  "bootstrap", "seed", "block", "ci", "circular", "hota"},
     "gt": {"dataset", "root" | "path", "split", "sha256", "n_points", "n_ids", "changes"},
     "methods": [{"name", "file", "format", "sha256", "frames", "metrics", "counts", "ci",
                  "pred_rows_outside_frames"}],
     "comparisons": [{"a", "b", "p_a_better": {"MOTA", "IDF1", "HOTA"}}]}

``gt.sha256`` is the sha256 of the scored GT track table (after the jump split) as canonical
JSON rows ``[frame, id, x, y]``: it names the tracks scored, whatever file or folder they came
from. Paths may be written ``$MVBENCH_DATA/...`` (:func:`mvbench.datasets.datapaths.expand_data_path`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mvbench.datasets.datapaths import expand_data_path
from mvbench.errors import UsageError
from mvbench.tracking.gt import gt_tracks_sha256
from mvbench.tracking.statistics import DEFAULT_BLOCK

def _named(preds) -> list[tuple[str, str]]:
    out = []
    for p in preds:
        s = str(p)
        name, _, path = s.partition("=") if "=" in s and not Path(expand_data_path(s)).exists() else ("", "", s)
        out.append((name or Path(expand_data_path(path)).stem, path))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise UsageError("two track files have the same method name", hint="name them NAME=PATH")
    return out


def _ground_truth(dataset, root, gt, split, gt_format, grid, kind):
    from mvbench.tracking.files import read_tracks

    if gt is not None:
        from mvbench.fileio import sha256_file
        from mvbench.tracking.checks import check_gt_rows
        g = read_tracks(expand_data_path(gt), gt_format, grid=grid)
        check_gt_rows(g, gt)
        return g, None, {"path": str(gt), "file_sha256": sha256_file(expand_data_path(gt)), "split": "all frames of the GT file"}
    if root is None and dataset is None:
        raise UsageError("no ground truth: pass dataset=, root= or gt=")
    from mvbench.datasets import find_dataset_root, load_dataset
    r = find_dataset_root(dataset, None) if root is None else Path(expand_data_path(root))
    ds = load_dataset(r, kind=kind)
    return ds.ground_truth(split), ds.split(split), {"root": str(root) if root is not None else str(r),
                                                      "split": split}


def track_eval(preds, dataset=None, root=None, gt=None, split="test", format="auto", gt_format="auto",
               radius=1.0, gt_jumps="split", bootstrap=1000, seed=0, block=DEFAULT_BLOCK, ci=95.0,
               hota="exact", circular=True, command=None) -> dict:
    """Score track files (``NAME=PATH`` or paths) against a dataset's GT tracks or a GT track file;
    the document described in the module docstring."""
    from mvbench import __version__
    from mvbench.fileio import sha256_file
    from mvbench.tracking.files import read_tracks
    from mvbench.tracking.gt import split_jumps
    from mvbench.tracking.run import _dataset
    from mvbench.tracking.statistics import track_report
    from mvbench.tracking.tracker import FRAME_RATES

    if gt_jumps not in ("split", "keep"):
        raise UsageError(f"gt_jumps must be 'split' or 'keep', not {gt_jumps!r}")
    named = _named(preds)
    if not named:
        raise UsageError("no track files to score")
    kind, grid = _dataset(dataset, None if root is None else expand_data_path(root))
    g, frames, info = _ground_truth(dataset, root, gt, split, gt_format, grid, kind)
    changes = 0
    if gt_jumps == "split" and kind is not None and kind.rstrip("+") in FRAME_RATES:
        g, rep = split_jumps(g, FRAME_RATES[kind.rstrip("+")])
        changes = int(len(rep))
    tracks = {n: read_tracks(expand_data_path(p), format, grid=grid) for n, p in named}
    rep = track_report(g, tracks, radius, bootstrap, seed, block, ci, frames, hota, circular)
    scored = np.asarray(rep["frames"], np.int64)
    methods = []
    for n, p in named:
        m = rep["methods"][n]
        outside = int((~np.isin(np.asarray(tracks[n]["frame"], np.int64), scored)).sum())
        methods.append({"name": n, "file": str(p), "format": format, "sha256": sha256_file(expand_data_path(p)),
                        "frames": int(scored.size), "metrics": m["metrics"], "counts": m["counts"], "ci": m["ci"],
                        "pred_rows_outside_frames": outside})
    return {"mvbench_version": __version__, "task": "tracking",
            "command": command or "mvbench eval --track " + " ".join(p for _, p in named),
            "settings": {"dataset": kind, "root": None if root is None else str(root), "split": split,
                         "radius": rep["radius"], "gt_jumps": gt_jumps, "format": format,
                         "gt_format": gt_format if gt is not None else None,
                         **{("bootstrap" if k == "resamples" else k): v for k, v in rep["bootstrap"].items()}},
            "gt": {"dataset": kind, **info, "sha256": gt_tracks_sha256(g), "n_points": int(len(g)),
                   "n_ids": int(g["id"].nunique()), "changes": changes},
            "methods": methods, "comparisons": rep["comparisons"]}
