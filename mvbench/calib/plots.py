"""Plots for check-calib: residual histograms, BEV residual maps, projected-grid overlays. matplotlib is imported inside each function (Agg backend)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mvbench.fileio import write_bytes
from mvbench.extras import figure_png, pyplot


def _save(fig, path, force: bool, dpi: int = 110) -> Path:
    """The figure as a deterministic PNG, written atomically."""
    return write_bytes(path, figure_png(fig, dpi), force)


def outline(ax, grid, **kw):
    """Draw a grid's extent as a rectangle."""
    x0, x1, y0, y1 = grid.extent
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], **{"color": "k", "lw": 1, **kw})


def residual_histograms(report, path, force: bool = False) -> Path:
    """Per camera: histogram of foot-point residuals (px), with and without distortion."""
    plt = pyplot()
    df = report.residuals
    df = df[~df["clipped"] & df["front"]]
    pre = "a" if report.model == "axis" else ""
    n = len(report.cameras)
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
    hi = float(np.nanquantile(df[pre + "err"], 0.99)) if len(df) else 1.0
    bins = np.linspace(0, max(hi, 1.0), 40)
    for k, (c, v) in enumerate(zip(report.cameras, report.verdicts)):
        ax = axes.flat[k]
        d = df[df["view"] == c["view"]]
        ax.hist(np.clip(d[pre + "err"], 0, bins[-1]), bins, color="C0", alpha=0.7, label="as calibrated")
        if c["sanity"]["has_distortion"]:
            ax.hist(np.clip(d[pre + "err_nodist"], 0, bins[-1]), bins, histtype="step", color="C3",
                    label="distortion ignored")
            ax.legend(fontsize=6)
        med = c["residuals"]["distortion"]["median_px"]
        ax.axvline(med, color="k", lw=0.8)
        ax.set_title(f"{c['name']} [{v.status}] median {med:.1f} px", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("residual (px)", fontsize=7)
    for ax in axes.flat[n:]:
        ax.axis("off")
    fig.suptitle(f"foot-point residuals, foot model '{report.model}' (unclipped boxes; values above the "
                 "99th percentile in the last bin)", fontsize=8)
    fig.tight_layout()
    return _save(fig, path, force)


def bev_residual_map(report, grid, path, force: bool = False, vmax: float | None = None) -> Path:
    """Median relative residual over the ground, pooled and per camera (1 m bins by default)."""
    plt = pyplot()
    maps = [("all cameras", report.bev)] + [(c["name"], b) for c, b in zip(report.cameras, report.bev_cameras)]
    n = len(maps)
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    x0, x1, y0, y1 = grid.extent
    aspect = (y1 - y0) / max(x1 - x0, 1e-9)
    w = 2.6 if aspect > 1.5 else 3.6
    fig, axes = plt.subplots(rows, cols, figsize=(w * cols, w * min(aspect, 2.5) * rows * 0.55 + 0.6), squeeze=False)
    if vmax is None:  # twice the verdict's warning level
        vmax = 2 * report.thresholds["rel_median_warn"]
    im = None
    for k, (title, b) in enumerate(maps):
        ax = axes.flat[k]
        e = b["extent"]
        im = ax.imshow(b["median"].T, origin="lower", extent=e, cmap="magma_r", vmin=0, vmax=vmax,
                       interpolation="nearest", aspect="equal")
        outline(ax, grid)
        ax.set_title(title, fontsize=8)
        ax.tick_params(labelsize=6)
    for ax in axes.flat[n:]:
        ax.axis("off")
    if im is not None:
        cb = fig.colorbar(im, ax=list(axes.flat[:n]), shrink=0.8)
        cb.set_label("median residual / box height", fontsize=7)
        cb.ax.tick_params(labelsize=6)
    fig.suptitle(f"where the foot-point residuals lie, foot model '{report.model}' (world X right, Y up, "
                 f"{report.bev['cell']:g} m bins, blank: < 3 boxes)", fontsize=8)
    return _save(fig, path, force)


def grid_overlay(image, cam, grid, path, force: bool = False, step: float = 1.0, foot=None, boxes=None) -> Path:
    """The image with the ground grid (every ``step`` m, yellow) and the area outline (cyan)
    projected into it; optional annotated foot points (N, 2 px, red circles) and box bottom
    centres (N, 2 px, green crosses). Drawn with OpenCV, written as JPEG (or PNG by suffix)."""
    from mvbench.extras import opencv, encode_image
    cv2 = opencv()
    img = np.ascontiguousarray(image[:, :, :3]).copy()
    h, w = img.shape[:2]
    x0, x1, y0, y1 = grid.extent

    def polyline(xy, colour, thick):
        # points barely in front of the camera project far outside the image: break the line there
        P = np.c_[xy, np.zeros(len(xy))]
        uv = cam.project(P)
        ok = (cam.depth(P) >= 0.5) & cam.in_image(uv, margin=max(w, h))
        runs = np.split(np.arange(len(uv)), np.flatnonzero(np.diff(ok.astype(int))) + 1)
        for r in runs:
            if len(r) >= 2 and ok[r[0]]:
                pts = np.rint(uv[r] * 4).astype(np.int32).reshape(-1, 1, 2)  # 2 fractional bits
                cv2.polylines(img, [pts], False, colour, thick, cv2.LINE_AA, shift=2)

    for x in np.arange(x0, x1 + 1e-9, step):
        polyline(np.stack([np.full(200, x), np.linspace(y0, y1, 200)], 1), (255, 230, 0), 1)
    for y in np.arange(y0, y1 + 1e-9, step):
        polyline(np.stack([np.linspace(x0, x1, 200), np.full(200, y)], 1), (255, 230, 0), 1)
    t = np.linspace(0, 1, 400)
    for a, b in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))):
        polyline(np.stack([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t], 1), (0, 255, 255), 3)
    for pts, kind in ((foot, "foot"), (boxes, "box")):
        if pts is None:
            continue
        for u, v in np.asarray(pts, dtype=np.float64).reshape(-1, 2):
            if not (np.isfinite(u) and np.isfinite(v)):
                continue
            c = (int(round(u)), int(round(v)))
            if kind == "foot":
                cv2.circle(img, c, 7, (255, 0, 0), 2, cv2.LINE_AA)
            else:
                cv2.drawMarker(img, c, (0, 255, 0), cv2.MARKER_CROSS, 14, 2)
    ext = Path(path).suffix.lower() or ".jpg"
    return write_bytes(path, encode_image(img, ext, quality=85), force)


