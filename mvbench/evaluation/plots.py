"""The bird's-eye-view plot of one frame: GT (matched / missed), predictions (TP / FP), the matches,
the area and the mask; optionally cameras and people outside the area (matplotlib through mvbench.extras, lazy).

One function draws it for ``mvbench eval --plot`` (one panel per method) and for the demo (one
method, with its cameras). Nothing here knows about camera models: callers pass what to draw.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class CameraMark:
    """A camera on the ground plane: its name, centre (x, y) and field-of-view polygon (k, 2), metres."""

    name: str
    center: tuple[float, float]
    fov: np.ndarray


def plot_frame(report, path: str | Path, frame: int | None = None, force: bool = False, *,
               methods: Sequence[int] | None = None, cameras: Sequence[CameraMark] = (),
               outside: np.ndarray | None = None, margin: tuple[float, float] | None = None) -> Path:
    """Write a PNG with one panel per method for ``frame`` (default: the first scored frame).

    ``methods``: indices into ``report.methods`` (default: every method, best first). GT points
    are circles (green = matched, orange = missed), predictions dots (green = TP, red cross =
    FP), a line joins each match; the area is outlined and outside the mask, if any, is shaded.
    ``cameras`` and ``outside`` (x, y of people outside the area) are drawn when given;
    ``margin`` (metres in x, y) widens the view beyond the area.
    """
    from mvbench.errors import UsageError
    from mvbench.extras import figure_png, pyplot
    from mvbench.fileio import write_bytes

    plt = pyplot()

    chosen = report.ranked() if methods is None else [report.methods[i] for i in methods]
    if not chosen:
        raise UsageError("nothing to plot: no methods")
    if frame is None:
        frame = int(chosen[0].result.frames[0]) if len(chosen[0].result.frames) else None
    if frame is None or not any(frame in set(m.result.frames.tolist()) for m in chosen):
        raise UsageError(f"frame {frame} was not scored", hint="pick one with --plot-frame")
    n = len(chosen)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 8.0), squeeze=False)
    gt = _columns(report.gt_columns)
    for ax, m in zip(axes[0], chosen):
        _area(ax, report, plt)
        _cameras(ax, cameras)
        if outside is not None and len(outside):
            ax.scatter(outside[:, 0], outside[:, 1], s=14, color="0.55", marker="s", label="outside the area")
        _points(ax, gt, _columns(m.columns), m.result.match_arrays, frame)
        c = _frame_counts(m.result, frame)
        ax.set_title(f"{m.name}, frame {frame}" + (f": TP {c[0]}, FP {c[1]}, FN {c[2]}" if c else ""), fontsize=9)
        if margin is not None and report.grid is not None:
            x0, x1, y0, y1 = report.grid.extent
            ax.set_xlim(x0 - margin[0], x1 + margin[0])
            ax.set_ylim(y0 - margin[1], y1 + margin[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    axes[0][0].legend(loc="lower left", fontsize=6, framealpha=0.9)
    fig.tight_layout()
    return write_bytes(path, figure_png(fig, dpi=110), force)


def _columns(table) -> dict[str, np.ndarray]:
    return {c: np.asarray(table[c]) for c in ("frame", "x", "y")}


def _area(ax, report, plt) -> None:
    if report.grid is not None:
        x0, x1, y0, y1 = report.grid.extent
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=True, fc="#f4f1e8", ec="#c9a227", lw=2,
                                   zorder=0))
    if report.mask is not None:                    # above the area's fill: outside the mask shaded
        mk = report.mask
        x0, y0 = mk.grid.origin
        ext = (x0, x0 + mk.grid.nx * mk.grid.cell, y0, y0 + mk.grid.ny * mk.grid.cell)
        ax.imshow(~mk.array.T, origin="lower", extent=ext, cmap="Greys", alpha=0.25, interpolation="nearest",
                  zorder=0.5)


#: Cameras closer than this (metres) share a label spot: their labels are stacked (Wildtrack's
#: CVLab1 and CVLab4 stand on one pole).
LABEL_CLASH_M = 1.5


def _cameras(ax, cameras: Sequence[CameraMark]) -> None:
    placed: list[tuple[float, float]] = []
    for cam in cameras:
        poly = np.asarray(cam.fov)
        ax.fill(poly[:, 0], poly[:, 1], color="tab:blue", alpha=0.05, lw=0)
        ax.plot(*cam.center, marker="^", color="tab:blue", ms=7)
        k = sum(np.hypot(cam.center[0] - x, cam.center[1] - y) < LABEL_CLASH_M for x, y in placed)
        placed.append(tuple(cam.center))
        ax.annotate(cam.name, cam.center, fontsize=6, xytext=(3, 3 + 7 * k), textcoords="offset points",
                    color="tab:blue")


def _points(ax, gt: dict, pred: dict, matches: dict, frame: int) -> None:
    """GT circles, prediction marks and match lines of one frame (rows matched by table position)."""
    gsel = np.flatnonzero(gt["frame"] == frame)
    psel = np.flatnonzero(pred["frame"] == frame)
    here = matches["frame"] == frame
    mg, mp = matches["gt"][here], matches["pred"][here]
    for a, b in zip(mg.tolist(), mp.tolist()):
        ax.plot([gt["x"][a], pred["x"][b]], [gt["y"][a], pred["y"][b]], color="tab:green", lw=0.8)
    gm = np.isin(gsel, mg)
    pm = np.isin(psel, mp)
    gx, gy, px, py = gt["x"][gsel], gt["y"][gsel], pred["x"][psel], pred["y"][psel]
    ax.scatter(gx[gm], gy[gm], s=70, facecolors="none", edgecolors="tab:green", label="GT matched")
    ax.scatter(gx[~gm], gy[~gm], s=70, facecolors="none", edgecolors="tab:orange", lw=1.5, label="GT missed (FN)")
    ax.scatter(px[pm], py[pm], s=14, color="tab:green", label="prediction TP")
    ax.scatter(px[~pm], py[~pm], s=40, marker="x", color="tab:red", label="prediction FP")


def _frame_counts(result, frame: int) -> tuple[int, int, int] | None:
    fc = result.frame_counts
    i = np.flatnonzero(fc["frame"] == frame)
    if not i.size:
        return None
    return int(fc["tp"][i[0]]), int(fc["fp"][i[0]]), int(fc["fn"][i[0]])
