"""The BEV preview of a mask (``mvbench mask`` writes it beside the .mask.json)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mvbench.fileio import write_bytes
from mvbench.extras import figure_png, pyplot


def _outline(ax, grid, **kw):
    x0, x1, y0, y1 = grid.extent
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], **{"color": "k", "lw": 1, **kw})


def mask_preview(mask_arr, mask_grid, path, train_xy=None, test_xy=None, compare=None, title: str = "",
                 force: bool = False) -> Path:
    """BEV preview: GT density of the train positions (grey), the kept cells (green fill and
    outline), test positions when given (orange), the outline of a compared mask (red).
    ``mask_arr`` bool (nx, ny) on ``mask_grid``; positions (N, 2) metres."""
    plt = pyplot()
    x0, x1, y0, y1 = mask_grid.extent
    aspect = (y1 - y0) / max(x1 - x0, 1e-9)
    tall = aspect > 1.5
    fig, ax = plt.subplots(figsize=(4.6, min(10.0, 3.6 * aspect + 1.0)) if tall else (7.5, 3.5 + 3.6 * aspect))
    cell = 0.25
    if train_xy is not None and len(train_xy):
        H, xe, ye = np.histogram2d(train_xy[:, 0], train_xy[:, 1], bins=[np.arange(x0, x1 + cell / 2, cell),
                                                                          np.arange(y0, y1 + cell / 2, cell)])
        im = ax.imshow(np.ma.masked_equal(H, 0).T, origin="lower", extent=(xe[0], xe[-1], ye[0], ye[-1]),
                       cmap="Greys", vmin=0, vmax=max(1.0, float(np.quantile(H[H > 0], 0.95))),
                       interpolation="nearest", aspect="equal")
        cb = fig.colorbar(im, ax=ax, shrink=0.5)
        cb.set_label("train positions per 25 cm cell", fontsize=7)
        cb.ax.tick_params(labelsize=6)
    xs = x0 + (np.arange(mask_grid.nx) + 0.5) * mask_grid.cell
    ys = y0 + (np.arange(mask_grid.ny) + 0.5) * mask_grid.cell
    m = mask_arr.T.astype(float)
    ax.contourf(xs, ys, m, levels=[0.5, 1.5], colors=["tab:green"], alpha=0.25)
    ax.contour(xs, ys, m, levels=[0.5], colors="tab:green", linewidths=1.2)
    ax.plot([], [], color="tab:green", lw=1.2, label="kept")
    if test_xy is not None and len(test_xy):
        ax.plot(test_xy[:, 0], test_xy[:, 1], ".", ms=1.0, color="tab:orange", label="test positions")
    if compare is not None:
        carr, cgrid, clabel = compare
        cx0, _, cy0, _ = cgrid.extent
        cxs = cx0 + (np.arange(cgrid.nx) + 0.5) * cgrid.cell
        cys = cy0 + (np.arange(cgrid.ny) + 0.5) * cgrid.cell
        ax.contour(cxs, cys, carr.T.astype(float), levels=[0.5], colors="red", linewidths=0.8, linestyles="--")
        ax.plot([], [], color="red", lw=0.8, ls="--", label=clabel)
    _outline(ax, mask_grid, color="0.3")
    ax.set_xlim(x0 - 0.5, x1 + 0.5)
    ax.set_ylim(y0 - 0.5, y1 + 0.5)
    ax.set_xlabel("X (m)", fontsize=8)
    ax.set_ylabel("Y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=6, loc="upper left", framealpha=0.8)
    ax.set_title(title, fontsize=7, wrap=True)
    fig.tight_layout()
    return write_bytes(path, figure_png(fig), force)
