"""Review contact sheets: every view with its boxes coloured by what the annotator decided, and
the bird's-eye view of the frame (PNG bytes; needs matplotlib, OpenCV for the images)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mvbench.extras import figure_png, pyplot
from mvbench.outside.model import FrameResult
from mvbench.outside.projection import project_person
from mvbench.views.detections2d import BOX

if TYPE_CHECKING:  # pragma: no cover
    from mvbench.datasets import Dataset

_COLOURS = {"annotated": "#2ca02c", "filtered": "#9a9a9a", "outside": "#ff7f0e", "inside": "#d62728",
            "missing_box": "#e377c2", "rejected": "#1f77b4"}
_LEGEND = ("green: annotated   grey: filtered detection   orange: proposed outside (id; dotted: expected, "
           "no box)   red: inside, not annotated   pink: missing box of an annotated person   blue dashed: rejected")


def _label(q, i) -> str:
    return str(q.track if q.track is not None else i)


def _who(r: FrameResult) -> dict:
    """detection -> (kind, label text) of every detection the annotator used."""
    who = {}
    for i, q in enumerate(r.outside):
        for d in q.detections.values():
            who[d] = ("outside", _label(q, i))
    for q in r.inside:
        for d in q.detections.values():
            who[d] = ("inside", "?")
    for m in r.missing_boxes:
        who[m["detection"]] = ("missing_box", str(m["person"]))
    for q, *_ in r.rejected:
        for d in q.detections.values():
            who.setdefault(d, ("rejected", ""))
    return who


def _image(ds: "Dataset", frame: int, v: int, view_width: int):
    """The view's image scaled to ``view_width`` px, or None (a sheet without it is still useful)."""
    if ds.image_path(frame, v) is None:
        return None
    w, h = ds.cameras[v].image_size
    try:
        import cv2
        img = ds.load_image(frame, v)
        return cv2.resize(img, (view_width, int(round(view_width * h / w))), interpolation=cv2.INTER_AREA)
    except Exception:  # a review sheet without the image is still useful
        return None


def _draw_view(ax, ds: "Dataset", r: FrameResult, v: int, ann, box, view, who, view_width: int) -> None:
    from matplotlib.patches import Rectangle
    cam = ds.cameras[v]
    w, h = cam.image_size
    img = _image(ds, r.frame, v, view_width)
    if img is not None:
        ax.imshow(img, extent=(0, w, h, 0))
    else:
        ax.add_patch(Rectangle((0, 0), w, h, color="#f2f2f2"))
    for b in ann.boxes[:, v]:
        if not np.isnan(b[0]):
            ax.add_patch(Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1], fill=False, lw=0.8, ec=_COLOURS["annotated"]))
    for d in np.flatnonzero(view == v):
        kind, label = who.get(int(d), ("filtered", ""))
        b = box[d]
        ax.add_patch(Rectangle((b[0], b[1]), b[2] - b[0], b[3] - b[1], fill=False,
                               lw=1.6 if kind != "filtered" else 0.6, ec=_COLOURS[kind],
                               ls="--" if kind == "rejected" else "-"))
        if label:
            ax.text(b[0], b[1], label, color=_COLOURS[kind], fontsize=7, va="bottom")
    # where an accepted outside person should appear in a view that has no box for it
    for q in r.outside:
        if v in q.contradicting:
            bottom, top = project_person(cam, q.xy[None], [q.height])
            hp = bottom[0, 1] - top[0, 1]
            ax.add_patch(Rectangle((bottom[0, 0] - 0.2 * hp, top[0, 1]), 0.4 * hp, hp, fill=False, lw=1.0,
                                   ec=_COLOURS["outside"], ls=":"))
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_title(f"{cam.name or 'view ' + str(v)} (view {v})", fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])


def _draw_bev(ax, ds: "Dataset", r: FrameResult, ann) -> None:
    from matplotlib.patches import Rectangle
    x0, x1, y0, y1 = ds.grid.extent
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="k", lw=1))
    cc = np.array([c.center[:2] for c in ds.cameras])
    ax.plot(cc[:, 0], cc[:, 1], "k^", ms=5)
    axy = ds.grid.pid_to_xy(ann.pids).reshape(-1, 2)
    ax.plot(axy[:, 0], axy[:, 1], "o", color=_COLOURS["annotated"], ms=3, label="annotated")
    for i, q in enumerate(r.outside):
        ax.plot(q.xy[0], q.xy[1], "o", color=_COLOURS["outside"], ms=4)
        ax.text(q.xy[0], q.xy[1], _label(q, i), fontsize=6, color=_COLOURS["outside"])
    for q in r.inside:
        ax.plot(q.xy[0], q.xy[1], "x", color=_COLOURS["inside"], ms=6)
    for q, *_ in r.rejected:
        ax.plot(q.xy[0], q.xy[1], ".", color=_COLOURS["rejected"], ms=3)
    # frame the area, the cameras and the accepted people (far rejected points would squash it)
    pts = np.concatenate([np.array([[x0, y0], [x1, y1]]), cc] + [q.xy[None] for q in r.outside + r.inside])
    lo, hi = pts.min(axis=0) - 2.0, pts.max(axis=0) + 2.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_title(f"frame {r.frame}: {len(r.outside)} outside, {len(r.inside)} inside unannotated, "
                 f"{len(r.missing_boxes)} missing boxes", fontsize=8)
    ax.tick_params(labelsize=6)


def review_sheet(ds: "Dataset", r: FrameResult, view_width: int = 480) -> bytes:
    """PNG bytes: every view (image when present) with the annotated boxes (green), filtered
    detections (grey), proposed outside people (orange, with their id; dotted where a view should
    show one but has no box), inside-unannotated (red), missing boxes (pink), rejected (blue,
    dashed); and the bird's-eye view of the frame."""
    plt = pyplot()

    V = ds.n_views
    ncols = min(4, V + 1)
    nrows = int(np.ceil((V + 1) / ncols))
    w0, h0 = ds.cameras[0].image_size
    fig, axes = plt.subplots(nrows, ncols, figsize=(ncols * 4.8, nrows * 4.8 * h0 / w0 + 0.6), dpi=100)
    axes = np.atleast_1d(axes).ravel()
    dets = r.detections
    has = dets is not None and len(dets)
    box = dets[list(BOX)].to_numpy() if has else np.zeros((0, 4))
    view = dets["view"].to_numpy() if has else np.zeros(0, int)
    ann = ds.annotations(r.frame)
    who = _who(r)
    for v in range(V):
        _draw_view(axes[v], ds, r, v, ann, box, view, who, view_width)
    _draw_bev(axes[V], ds, r, ann)
    for k in range(V + 1, len(axes)):
        axes[k].axis("off")
    fig.suptitle(_LEGEND, fontsize=8, y=0.995)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return figure_png(fig, dpi=100)
