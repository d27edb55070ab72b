"""`mvbench demo`: the whole pipeline on a built-in synthetic set, end to end, with no download.

1. a small synthetic Wildtrack-like set (``mvbench synth``), cached in ``OUT/data``;
2. predictions on its test split from the best detector mvbench ships (:func:`predict`; today the
   geometric baseline below; swap in another method by adding it to :data:`PREDICTORS`);
3. the score, exactly as ``mvbench eval OUT/predictions/<method>.csv --root OUT/data`` computes it
   (strict mode, 0.5 m, frame-bootstrap CIs);
4. a bird's-eye-view plot and a per-view overlay of one test frame.

The geometric baseline is honest about what it is: it starts from the *annotated* boxes (an
oracle 2D detector), degraded by the noise of :func:`mvbench.views.detections2d.detections_from_annotations`
(edge jitter, misses, false boxes), so it measures the multiview geometry, not a detector. Each
box whose feet are inside the image and whose implied height (box top on the vertical plane
through the foot) is a person's casts its bottom centre onto the ground and votes there with its
own uncertainty (long along the viewing ray, where one pixel moves a far foot by metres); the
peaks of the summed votes of all views are the detections (:func:`predict_votes`). A simpler
variant that clusters the ground points (:func:`predict_geometric`, 'box-clusters') is kept for
comparison.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from mvbench.errors import UsageError
from mvbench.extras import available, require
from mvbench.views.visibility import PERSON_HEIGHT, count_seeing_person

DEFAULT_OUT = "mvbench-demo"
#: the cached synthetic set: 100 Wildtrack-like frames (test split = the last 10) at 480 x 270
DEMO_SYNTH = {"rig": "wildtrack", "frames": 100, "people": 20, "outside": 10, "scale": 0.25, "seed": 0,
              "image_format": "jpg", "density": "wildtrack"}   # named, so a cache of a uniform set is not reused
#: noise of the oracle boxes (pixels of the 480 x 270 images, probabilities)
BOX_NOISE = {"jitter": 1.0, "miss": 0.1, "false": 0.05}
METHOD = "geometric-baseline"


# ---- the predictor -----------------------------------------------------------------------------
def predict_geometric(ds, frames, seed: int = 0, noise: dict | None = None, merge_radius: float = 0.6,
                      heights=(1.2, 2.3), max_sigma: float = 1.0) -> "pd.DataFrame":
    """BEV detections (frame, x, y metres, score in [0, 1]) from noisy oracle boxes (see module doc).

    A box's ground point is dropped when one pixel of foot error moves it by more than
    ``max_sigma`` metres (people far from that camera); the others are averaged per cluster with
    weights 1 / sigma². ``score`` = supporting views / views that can see the spot.
    """
    import pandas as pd
    from scipy.cluster.hierarchy import fcluster, linkage

    from mvbench.views.detections2d import detections_from_annotations

    noise = dict(BOX_NOISE if noise is None else noise)
    boxes = detections_from_annotations(ds, frames, outside=ds.has_outside, seed=seed, **noise)
    rows = []
    for f, g in boxes.groupby("frame", sort=True):
        pts, views, weights = [], [], []
        for v, gv in g.groupby("view", sort=True):
            cam = ds.cameras[int(v)]
            w, h = cam.image_size
            b = gv[["xmin", "ymin", "xmax", "ymax"]].to_numpy(np.float64)
            keep = b[:, 3] < h - 1.5  # feet not cut off by the bottom border
            b = b[keep]
            if not len(b):
                continue
            foot_px = np.c_[(b[:, 0] + b[:, 2]) / 2, b[:, 3]]
            foot, ok = cam.ground_points(foot_px, return_mask=True)
            head = cam.vertical_plane_points(np.c_[foot_px[:, 0], b[:, 1]], np.nan_to_num(foot[:, :2]))
            height = head[:, 2] - 0.0
            ok &= np.isfinite(height) & (height >= heights[0]) & (height <= heights[1])
            # how far the ground point moves per pixel of foot error: far people are uncertain
            foot2 = cam.ground_points(foot_px + [0.0, 1.0])
            sigma = np.linalg.norm(foot2[:, :2] - foot[:, :2], axis=1)
            ok &= np.isfinite(sigma) & (sigma <= max_sigma)
            pts.append(foot[ok, :2])
            views.append(np.full(int(ok.sum()), int(v)))
            weights.append(1.0 / (sigma[ok] ** 2 + 0.02 ** 2))
        if not pts or not sum(len(p) for p in pts):
            continue
        P, V, W = np.concatenate(pts), np.concatenate(views), np.concatenate(weights)
        labels = np.zeros(len(P), np.int64) if len(P) == 1 else \
            fcluster(linkage(P, method="average"), t=merge_radius, criterion="distance") - 1
        for c in np.unique(labels):
            m = labels == c
            xy = (P[m] * W[m, None]).sum(0) / W[m].sum()
            support = len(np.unique(V[m]))
            can_see = count_seeing_person(ds.cameras, xy)
            if support >= min(2, max(can_see, 1)) and ds.grid.contains(xy[None])[0]:
                rows.append((int(f), float(xy[0]), float(xy[1]), min(1.0, support / max(can_see, 1))))
    return pd.DataFrame(rows, columns=["frame", "x", "y", "score"]).astype(
        {"frame": np.int64, "x": np.float64, "y": np.float64, "score": np.float64})


def predict_votes(ds, frames, seed: int = 0, noise: dict | None = None, cell: float = 0.1,
                  sigma_px: float = 1.0, floor: float = 0.12, min_votes: float = 1.3, nms: float = 0.45,
                  heights=(1.2, 2.3)) -> "pd.DataFrame":
    """BEV detections from noisy oracle boxes by ground-plane voting.

    Each kept box (feet inside the image, a person's height) votes on a ``cell``-metre ground grid
    with an anisotropic Gaussian around its foot point: along the camera's viewing direction its
    spread is how far one ``sigma_px`` pixel of foot error moves the point, across it likewise
    (plus ``floor`` metres). A view's map is the maximum over its boxes, the vote map the sum over
    views; its local maxima (``nms`` metres apart) with at least ``min_votes`` are detections,
    refined to the vote-weighted centroid of their 3 x 3 cells. ``score`` = votes / views that
    can see the spot (capped at 1).
    """
    import pandas as pd
    from scipy.ndimage import maximum_filter

    from mvbench.views.detections2d import detections_from_annotations

    noise = dict(BOX_NOISE if noise is None else noise)
    boxes = detections_from_annotations(ds, frames, outside=ds.has_outside, seed=seed, **noise)
    x0, x1, y0, y1 = ds.grid.extent
    nx, ny = int(round((x1 - x0) / cell)), int(round((y1 - y0) / cell))
    cx = x0 + (np.arange(nx) + 0.5) * cell
    cy = y0 + (np.arange(ny) + 0.5) * cell
    rows = []
    for f, g in boxes.groupby("frame", sort=True):
        total = np.zeros((nx, ny))
        for v, gv in g.groupby("view", sort=True):
            cam = ds.cameras[int(v)]
            w, h = cam.image_size
            b = gv[["xmin", "ymin", "xmax", "ymax"]].to_numpy(np.float64)
            b = b[b[:, 3] < h - 1.5]
            if not len(b):
                continue
            fp = np.c_[(b[:, 0] + b[:, 2]) / 2, b[:, 3]]
            foot, ok = cam.ground_points(fp, return_mask=True)
            head = cam.vertical_plane_points(np.c_[fp[:, 0], b[:, 1]], np.nan_to_num(foot[:, :2]))
            ok &= np.isfinite(head[:, 2]) & (head[:, 2] >= heights[0]) & (head[:, 2] <= heights[1])
            dv = cam.ground_points(fp + [0.0, 1.0])[:, :2] - foot[:, :2]
            du = cam.ground_points(fp + [1.0, 0.0])[:, :2] - foot[:, :2]
            vmap = np.zeros((nx, ny))
            for i in np.flatnonzero(ok & np.isfinite(dv).all(1) & np.isfinite(du).all(1)):
                p = foot[i, :2]
                along = p - cam.center[:2]
                along /= max(np.linalg.norm(along), 1e-9)
                across = np.array([-along[1], along[0]])
                sa = np.hypot(np.linalg.norm(dv[i]) * sigma_px, floor)
                sc = np.hypot(np.linalg.norm(du[i]) * sigma_px, floor)
                r = 3.0 * max(sa, sc)
                ia = slice(max(0, int((p[0] - r - x0) / cell)), min(nx, int((p[0] + r - x0) / cell) + 1))
                ib = slice(max(0, int((p[1] - r - y0) / cell)), min(ny, int((p[1] + r - y0) / cell) + 1))
                if ia.start >= ia.stop or ib.start >= ib.stop:
                    continue
                dx = cx[ia][:, None] - p[0]
                dy = cy[ib][None, :] - p[1]
                a = dx * along[0] + dy * along[1]
                c = dx * across[0] + dy * across[1]
                np.maximum(vmap[ia, ib], np.exp(-0.5 * ((a / sa) ** 2 + (c / sc) ** 2)), out=vmap[ia, ib])
            total += vmap
        k = max(3, int(round(nms / cell)) | 1)
        peaks = (total == maximum_filter(total, size=k, mode="constant")) & (total >= min_votes)
        for i, j in zip(*np.nonzero(peaks)):
            sl = (slice(max(0, i - 1), i + 2), slice(max(0, j - 1), j + 2))
            wts = total[sl]
            xy = np.array([(wts.sum(1) * cx[sl[0]]).sum(), (wts.sum(0) * cy[sl[1]]).sum()]) / wts.sum()
            can_see = count_seeing_person(ds.cameras, xy)
            rows.append((int(f), float(xy[0]), float(xy[1]), float(min(1.0, total[i, j] / max(can_see, 1)))))
    return pd.DataFrame(rows, columns=["frame", "x", "y", "score"]).astype(
        {"frame": np.int64, "x": np.float64, "y": np.float64, "score": np.float64})


def predict_mvchm(ds, frames, seed: int = 0):
    """The reference MvCHM baseline (mvbench.baseline), trained once on the set's train split."""
    from mvbench.baseline.demo import predict_mvchm as run
    return run(ds, frames, seed=seed)


MVCHM = "mvchm-baseline"
#: name -> function(ds, frames, seed) -> DataFrame(frame, x, y, score)
PREDICTORS = {MVCHM: predict_mvchm, METHOD: predict_votes, "box-clusters": predict_geometric}


def default_methods() -> list[str]:
    """The MvCHM baseline and the geometric baseline when torch is installed, else the latter."""
    return [MVCHM, METHOD] if available("torch") else [METHOD]


def predict(ds, frames, method: str = METHOD, seed: int = 0):
    """The demo's detector, by name (see PREDICTORS)."""
    if method not in PREDICTORS:
        raise UsageError(f"unknown demo method {method!r}", hint="use one of " + ", ".join(PREDICTORS))
    return PREDICTORS[method](ds, frames, seed=seed)


# ---- the synthetic set, cached ------------------------------------------------------------------
def ensure_dataset(root: Path, echo=print, synth_args: dict | None = None) -> tuple[Path, bool]:
    """Generate the demo set in ``root`` unless an identical one (same args and mvbench version)
    is there already. Returns (root, generated)."""
    from mvbench._version import __version__
    from mvbench.synth.scene import MARKER, synth

    args = dict(DEMO_SYNTH if synth_args is None else synth_args)
    marker = root / MARKER
    if marker.is_file():
        try:
            m = json.loads(marker.read_text())
            a = m.get("args", {})
            same = all(a.get(k) == v for k, v in args.items()) and m.get("mvbench_version") == __version__
        except (OSError, ValueError):
            same = False
        if same:
            echo(f"synthetic set: cached in {root}")
            return root, False
    echo(f"synthetic set: generating {args['frames']} frames x 7 views of a {args['rig']}-like scene in {root} ...")
    r = synth(root, force=True, **args)
    echo(f"synthetic set: {r.n_images} images, {r.n_boxes} boxes in {r.seconds['total']:.1f} s")
    return root, True


# ---- pictures -----------------------------------------------------------------------------------
def plot_bev(ds, report, frame: int, path: Path, method_index: int = 0) -> Path:
    """Top view of one frame (:func:`mvbench.evaluation.plots.plot_frame`, one method) with the
    cameras and their fields of view and the people outside the area."""
    from mvbench.evaluation.plots import CameraMark, plot_frame

    cams = []
    for cam in ds.cameras:
        c = cam.center
        w, h = cam.image_size
        far = []
        for u in np.linspace(0, w - 1, 9):
            o, d = cam.rays(np.array([[u, h * 0.55]]))
            dh = d[0, :2] / max(np.linalg.norm(d[0, :2]), 1e-9)
            far.append(c[:2] + 14.0 * dh)
        cams.append(CameraMark(cam.name, (float(c[0]), float(c[1])), np.vstack([c[:2], far])))
    outs = ds.outside(frame) or []  # None: the frame has no outside file
    oxy = np.array([o.xy for o in outs]) if outs else None
    return plot_frame(report, path, frame, force=True, methods=[method_index], cameras=cams, outside=oxy,
                      margin=(6.0, 4.0))


def draw_overlay(ds, report, frame: int, path: Path, cols: int = 2, method_index: int = 0) -> Path:
    """Every view of one frame: annotated boxes (green), outside people's boxes (grey),
    predicted positions drawn as 1.7 m posts (red, foot dot)."""
    import cv2

    from mvbench.fileio import write_bytes
    from mvbench.extras import encode_image

    m = report.methods[method_index]
    pred = m.pred
    pred = pred[pred["frame"] == frame]
    people = ds.people(frame)
    outs = ds.outside(frame) or []  # None: the frame has no outside file
    tiles = []
    for v, cam in enumerate(ds.cameras):
        img = np.ascontiguousarray(ds.load_image(frame, v)[:, :, ::-1])  # BGR for OpenCV drawing
        for p in people:
            b = p.boxes[v]
            if b is not None:
                cv2.rectangle(img, (int(b.xmin), int(b.ymin)), (int(b.xmax), int(b.ymax)), (60, 200, 60), 1)
        for o in outs:
            b = o.boxes[v]
            if b is not None:
                cv2.rectangle(img, (int(b.xmin), int(b.ymin)), (int(b.xmax), int(b.ymax)), (170, 170, 170), 1)
        if len(pred):
            xy = pred[["x", "y"]].to_numpy()
            foot = cam.project(np.c_[xy, np.zeros(len(xy))])
            head = cam.project(np.c_[xy, np.full(len(xy), PERSON_HEIGHT)])
            for a, b in zip(foot, head):
                if np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and cam.in_image(a[None], margin=50)[0]:
                    cv2.line(img, tuple(int(round(t)) for t in a), tuple(int(round(t)) for t in b), (40, 40, 230), 1)
                    cv2.circle(img, tuple(int(round(t)) for t in a), 2, (40, 40, 230), -1)
        cv2.rectangle(img, (0, 0), (150, 16), (0, 0, 0), -1)
        cv2.putText(img, f"C{v + 1} {cam.name}", (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(img)
    while len(tiles) % cols:
        tiles.append(np.zeros_like(tiles[0]))
    grid = np.vstack([np.hstack(tiles[i:i + cols]) for i in range(0, len(tiles), cols)])
    write_bytes(path, encode_image(grid[:, :, ::-1], ".png"), force=True)
    return path


# ---- the demo -----------------------------------------------------------------------------------
def demo(out=DEFAULT_OUT, methods=None, seed: int = 0, bootstrap: int = 1000, echo=print,
         synth_args: dict | None = None, force: bool = False) -> dict:
    """Run the demo into ``out``; returns {'report', 'paths', 'seconds'}. ``methods``: names in
    :data:`PREDICTORS` (default :func:`default_methods`); the pictures show the first. ``out`` must
    be new or empty, or (``force``) a folder demo made: a re-run reuses its synthetic set (and
    the trained baseline) and replaces the predictions, scores and pictures, all at once
    (:mod:`mvbench.demo.folder`)."""
    from mvbench.demo import folder

    from mvbench.bounds import MAX_TRACK_BOOTSTRAP, check_resamples, check_seed
    bootstrap, seed = check_resamples(bootstrap, most=MAX_TRACK_BOOTSTRAP), check_seed(seed)   # it also tracks
    require("mvbench demo", "cv2")
    methods = list(methods or default_methods())
    for m in methods:
        if m not in PREDICTORS:
            raise UsageError(f"unknown demo method {m!r}", hint="use one of " + ", ".join(PREDICTORS))
    final, exists = folder.plan(out, force)
    work = folder.start(final, exists)
    shown = str(Path(out))                   # every path is printed and recorded as the final one

    def say(text):
        echo(str(text).replace(str(work), shown))
    try:
        res = _run(work, methods, seed, bootstrap, say, synth_args, lambda doc: folder.relocate(doc, work, shown))
        folder.commit(work, final, exists, {"methods": methods, "seed": seed, "bootstrap": bootstrap})
    except BaseException:
        folder.abort(work)
        raise
    res["paths"] = {k: Path(str(p).replace(str(work), shown)) for k, p in res["paths"].items()}
    for r in (res["report"], res["tracking"]):
        _relocate_report(r, lambda doc: folder.relocate(doc, work, shown))
    return res


def _relocate_report(report, relocate) -> None:
    """The paths a report holds (its command, settings, GT and method files), named as final."""
    report.command = relocate(report.command)
    report.settings = relocate(report.settings)
    report.gt_info = relocate(report.gt_info)
    for m in report.methods:
        m.file = relocate(m.file)


def _run(out: Path, methods, seed, bootstrap, echo, synth_args, relocate) -> dict:
    """The demo's steps, writing into ``out`` (the work folder); ``relocate`` names its paths as final."""
    from mvbench.datasets import load_dataset
    from mvbench.evaluation import report as rep
    from mvbench.evaluation.run import evaluate_files
    from mvbench.evaluation.files.writers import write_detections
    from mvbench.fileio import prepare_dir, write_json

    t0 = time.perf_counter()
    data, _ = ensure_dataset(out / "data", echo, synth_args)
    t_data = time.perf_counter() - t0
    ds = load_dataset(data)
    test = ds.split("test")
    t1 = time.perf_counter()
    pred_paths = []
    for method in methods:
        pred = predict(ds, test, method, seed=seed)
        pred_path = prepare_dir(out / "predictions") / f"{method}.csv"
        write_detections(pred, pred_path, "csv", force=True)
        pred_paths.append(pred_path)
        echo(f"predictions: {len(pred)} detections on the {len(test)} test frames ({test[0]}..{test[-1]}) "
             f"from {method}")
    t2 = time.perf_counter()
    listed = " ".join(str(p) for p in pred_paths)
    report = evaluate_files([str(p) for p in pred_paths], root=str(data), split="test", bootstrap=bootstrap,
                            seed=seed, command=f"mvbench eval {listed} --root {data}")
    echo("")
    echo(rep.table(report))
    echo("")
    paths = {"data": data, **{f"predictions ({m})": p for m, p in zip(methods, pred_paths)}}
    paths["scores"] = out / "eval.json"
    write_json(paths["scores"], relocate(rep.json_document(report)), force=True)
    tracking = track_and_score(data, methods, pred_paths, out, bootstrap, seed, echo, relocate)
    paths.update(tracking["paths"])
    t3 = time.perf_counter()
    # the pictures: the first method, on the test frame with the most people
    first = next(i for i, m in enumerate(report.methods) if m.name == methods[0])
    pf = report.methods[first].result.per_frame
    frame = int(pf.sort_values(["n_gt", "frame"], ascending=[False, True]).iloc[0]["frame"])
    paths["bev"] = plot_bev(ds, report, frame, out / f"bev_frame{frame}.png", method_index=first)
    paths["overlay"] = draw_overlay(ds, report, frame, out / f"overlay_frame{frame}.png", method_index=first)
    t4 = time.perf_counter()
    seconds = {"data": t_data, "predict": t2 - t1, "eval": t3 - t2, "pictures": t4 - t3, "total": t4 - t0}
    echo("wrote:")
    width = max(len(k) for k in paths)
    for k, p in paths.items():
        echo(f"  {k.ljust(width)}  {p}")
    echo(f"done in {seconds['total']:.1f} s. Score the predictions yourself with:\n"
         f"  mvbench eval {listed} --root {data}")
    return {"report": report, "paths": paths, "seconds": seconds, "frame": frame, "tracking": tracking["report"]}


def track_and_score(data: Path, methods, pred_paths, out: Path, bootstrap: int, seed: int, echo=print,
                    relocate=lambda doc: doc) -> dict:
    """Track each method's detections with the reference tracker (``mvbench track``) and score
    the tracks as ``mvbench eval TRACKS --track --root DATA`` does; prints the tracking table.
    The detection scores are untouched (the tracks are separate files)."""
    from mvbench.fileio import prepare_dir, write_json
    from mvbench.tracking import eval_report
    from mvbench.tracking.eval_files import evaluate_tracks
    from mvbench.tracking.run import track_file

    folder = prepare_dir(out / "tracks", what="demo tracks")
    paths = {f"tracks ({m})": folder / f"{m}.csv" for m in methods}
    for p, t in zip(pred_paths, paths.values()):
        track_file(str(p), str(t), root=str(data), force=True)
    listed = " ".join(str(t) for t in paths.values())
    report = evaluate_tracks([str(t) for t in paths.values()], root=str(data), split="test", bootstrap=bootstrap,
                             seed=seed, command=f"mvbench eval {listed} --root {data} --track",
                             warn=lambda msg: echo(f"warning: {msg}"))
    echo(eval_report.table(report))
    echo("")
    paths["track scores"] = out / "eval_tracks.json"
    write_json(paths["track scores"], relocate(eval_report.json_document(report)), force=True)
    return {"report": report, "paths": paths}
