"""Decoding: BEV heatmap -> detections in metres (peak picking + threshold), and writing them.

Peaks are the cells equal to the maximum of their ``nms`` x ``nms`` neighbourhood (7 x 7 as in
MvCHM) whose probability is >= ``threshold``. A peak is placed at its pillar's centre, or, with
``refine`` (an mvbench addition, on by default), at the probability-weighted centroid of its
3 x 3 neighbourhood, which removes most of the 10 cm quantisation.
"""
from __future__ import annotations

import numpy as np

from mvbench.baseline.pillars import PillarGrid

#: ``predict --all-scores`` keeps every peak whose probability reaches this floor (for AP and
#: the threshold curve of ``mvbench eval``; the peaks below it are background noise).
ALL_SCORES_FLOOR = 0.01


def find_peaks(prob: np.ndarray, threshold: float, nms: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """(gx, gy) int arrays of the local maxima of ``prob`` (nx, ny) that reach ``threshold``."""
    from scipy.ndimage import maximum_filter
    mx = maximum_filter(prob, size=nms, mode="constant", cval=-np.inf)
    gx, gy = np.nonzero((prob >= mx) & (prob >= threshold))
    return gx, gy


def decode(prob: np.ndarray, pgrid: PillarGrid, threshold: float = 0.5, nms: int = 7,
           refine: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Heatmap probabilities (nx, ny) -> (xy (k, 2) metres, score (k,)), sorted by score."""
    prob = np.asarray(prob, dtype=np.float32)
    gx, gy = find_peaks(prob, threshold, nms)
    score = prob[gx, gy]
    if refine and len(gx):
        nx, ny = prob.shape
        off = np.arange(-1, 2)
        ix = np.clip(gx[:, None, None] + off[None, :, None], 0, nx - 1)
        iy = np.clip(gy[:, None, None] + off[None, None, :], 0, ny - 1)
        w = prob[ix, iy]
        valid = ((gx[:, None, None] + off[None, :, None] >= 0) & (gx[:, None, None] + off[None, :, None] < nx)
                 & (gy[:, None, None] + off[None, None, :] >= 0) & (gy[:, None, None] + off[None, None, :] < ny))
        w = np.where(valid, w, 0.0)
        s = w.sum(axis=(1, 2))
        s_safe = np.where(s > 0, s, 1.0)  # an all-zero neighbourhood (underflowed sigmoid): the pillar centre
        fx = gx + (w * off[None, :, None]).sum(axis=(1, 2)) / s_safe
        fy = gy + (w * off[None, None, :]).sum(axis=(1, 2)) / s_safe
        xy = pgrid.centre_of(fx, fy)
    else:
        xy = pgrid.centre_of(gx, gy)
    order = np.argsort(-score, kind="stable")
    return xy[order], score[order]


def detections_table(frames, xys, scores) -> "pd.DataFrame":
    """Per-frame decoded outputs -> DataFrame[frame, x, y, score] (metres), frame-sorted."""
    import pandas as pd
    f = np.concatenate([np.full(len(s), fr, np.int64) for fr, s in zip(frames, scores)]) if frames else np.zeros(0, np.int64)
    xy = np.concatenate([np.asarray(x).reshape(-1, 2) for x in xys]) if frames else np.zeros((0, 2))
    sc = np.concatenate([np.asarray(s, np.float64) for s in scores]) if frames else np.zeros(0)
    return pd.DataFrame({"frame": f, "x": xy[:, 0], "y": xy[:, 1], "score": np.round(sc, 6)})


def write_predictions(df, path, force: bool = False, grid=None, text_score: bool = False):
    """Write detections with :func:`mvbench.evaluation.files.writers.write_detections`: '.txt' -> the field's
    grid text (cells of ``grid``, rounded: needs the dataset grid; ``text_score``: a 4th column, the
    score), '.json' -> mvbench JSON, anything else -> CSV in metres (frame,x,y,score)."""
    from pathlib import Path

    from mvbench.evaluation.files.writers import write_detections
    p = Path(path)
    if p.suffix.lower() == ".txt":
        if grid is None:
            from mvbench.errors import UsageError
            raise UsageError("the grid text format needs the dataset grid", p, hint="pass grid=dataset.grid")
        cells = grid.xy_to_cell(df[["x", "y"]].to_numpy())
        snapped = df.assign(**dict(zip(("x", "y"), grid.cell_to_xy(cells).T)))
        return write_detections(snapped, p, format="mvdet", grid=grid, force=force, text_score=text_score)
    return write_detections(df, p, format="json" if p.suffix.lower() == ".json" else "csv", force=force)


def write_sequence_predictions(df, path, force: bool = False):
    """Write a collection's detections as CSV ``sequence,frame,x,y,score`` (metres, each sequence in
    its own world frame; ``-`` = standard output), atomically. Names are quoted as CSV needs."""
    import csv

    from mvbench.fileio import atomic_open
    cols = ["sequence", "frame", "x", "y"] + (["score"] if "score" in df.columns else [])
    with atomic_open(path, "w", force) as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for row in zip(*[df[c].tolist() for c in cols]):
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])
    return path
