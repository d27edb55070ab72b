"""Track trails on the ground plane (BEV), with the identity switches of the CLEAR matcher marked.

GT trails are grey, predicted trails coloured per id (a fixed palette cycled by id), both in
metres. A red cross marks every GT row where the CLEAR MOT matching (as py-motmetrics) charges
an identity switch; a short red segment joins it to the prediction it switched to. The PNG is
deterministic (``mvbench.extras.figure_png``) and written atomically (never overwritten
without ``force``).
"""
from __future__ import annotations

import numpy as np

from mvbench.evaluation.files.frameset import distinct, union
from mvbench.tracking.metrics import DEFAULT_RADIUS

#: tab10 colours, cycled by predicted id (no dependence on matplotlib's colour cycle state).
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")


def switches(gt, pred, radius: float = DEFAULT_RADIUS, frames=None):
    """(frame, GT x, y, prediction x, y) of every identity switch of the CLEAR matcher."""
    from mvbench.tracking.clear import SWITCH, clear_events
    from mvbench.tracking.metrics import prepare
    from mvbench.tracking.tracks import as_tracks

    fd = prepare(as_tracks(gt), as_tracks(pred), float(radius), frames)
    ev = clear_events(fd)
    g = np.flatnonzero(ev.status == SWITCH)
    p = ev.match[g]
    return np.column_stack([fd.frames[fd.g_fi[g]], fd.g_xy[g], fd.p_xy[p]]) if g.size else np.zeros((0, 5))


def _trails(ax, t, colour_of, width, alpha, label):
    first = True
    for tid, d in t.groupby("id", sort=True):
        d = d.sort_values("frame")
        ax.plot(d["x"].to_numpy(), d["y"].to_numpy(), "-", color=colour_of(int(tid)), lw=width, alpha=alpha,
                label=label if first else None)
        first = False


def plot_tracks(gt, pred, path, frames=None, radius: float = DEFAULT_RADIUS, title: str | None = None,
                force: bool = False, dpi: int = 110) -> dict:
    """Draw GT and predicted trails on the BEV with the identity switches marked, write a PNG.

    ``frames``: only these frames (default: every frame of either table). Returns {"path",
    "switches", "gt_tracks", "pred_tracks", "frames"}.
    """
    from mvbench.fileio import check_writable, write_bytes
    from mvbench.extras import figure_png, pyplot
    from mvbench.tracking.tracks import as_tracks

    check_writable(path, force)
    gt, pred = as_tracks(gt), as_tracks(pred)
    if frames is not None:
        keep = distinct(np.asarray(frames, np.int64))
        gt, pred = gt[gt["frame"].isin(keep)], pred[pred["frame"].isin(keep)]
    sw = switches(gt, pred, radius, frames)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    _trails(ax, gt, lambda i: "#b0b0b0", 3.0, 0.9, "GT")
    _trails(ax, pred, lambda i: PALETTE[i % len(PALETTE)], 1.2, 0.95, "predicted")
    if len(sw):
        for f, gx, gy, px, py in sw:
            ax.plot([gx, px], [gy, py], "-", color="#d62728", lw=1.0)
        ax.plot(sw[:, 1], sw[:, 2], "x", color="#d62728", ms=8, mew=2, label=f"ID switch ({len(sw)})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    n_frames = int(union(gt["frame"], pred["frame"]).size)
    ax.set_title(title or f"tracks: {gt['id'].nunique()} GT, {pred['id'].nunique()} predicted, "
                 f"{n_frames} frames, radius {float(radius):g} m", fontsize=9)
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, lw=0.3)
    write_bytes(path, figure_png(fig, dpi), force=force)
    return {"path": str(path), "switches": int(len(sw)), "gt_tracks": int(gt["id"].nunique()),
            "pred_tracks": int(pred["id"].nunique()), "frames": n_frames}
