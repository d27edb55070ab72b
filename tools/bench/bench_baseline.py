"""Benchmarks of the MvCHM baseline (figures go to docs/baseline.md).

    python tools/bench/bench_baseline.py cardboard            # cardboards of a Wildtrack-size frame
    python tools/bench/bench_baseline.py geometry             # cardboard vs true person plane, real rig
    python tools/bench/bench_baseline.py detector --root SYNTH  # the classical detector's 2D recall/precision
    python tools/bench/bench_baseline.py recall-by-views --root ROOT --pred PRED  # recall vs views with a box
    python tools/bench/bench_baseline.py inference --ckpt RUN/model.pt [--root ROOT]
    python tools/bench/bench_baseline.py train-memory [--config cpu] [--frames 8]

``cardboard``: 7 views (the real Wildtrack rig when tests/data is present, else a synthetic
ring of 7 cameras), 25 people standing in the area, boxes = the 1080p image boxes of a
0.5 x 0.5 x 1.75 m person, RGB images of 1920 x 1080, sample rate 0.3: median wall time of
``build_cardboards`` over repeated runs. Target: < 50 ms.
``inference``: boxes -> standing points -> cardboards -> pillars -> network -> decoding per
frame, CPU config, frames/s (target >= 5). ``train-memory``: peak resident memory of a short
training run (``ru_maxrss``) and seconds per training frame.
"""
from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))


def wildtrack_like_rig():
    """The real Wildtrack cameras when available, else 7 synthetic cameras around the area."""
    from mvbench.grid import WILDTRACK_GRID
    root = REPO / "tests" / "data" / "wildtrack"
    if root.is_dir():
        from mvbench.datasets import load_dataset
        ds = load_dataset(root)
        return ds.cameras, ds.grid, "real Wildtrack calibration"
    from mvbench.geometry import Camera
    cams = []
    for k in range(7):
        a = 2 * np.pi * k / 7
        C = np.array([3 + 12 * np.cos(a), 9 + 22 * np.sin(a), 3.0])
        f = np.array([3.0, 9.0, 0.0]) - C
        f /= np.linalg.norm(f)
        x = np.cross(f, [0, 0, 1.0]); x /= np.linalg.norm(x)
        R = np.stack([x, np.cross(f, x), f])
        cams.append(Camera(np.array([[1700, 0, 960], [0, 1700, 540], [0, 0, 1.0]]), R, -R @ C))
    return cams, WILDTRACK_GRID, "synthetic 7-camera ring"


def people_boxes(cameras, grid, n_people=25, seed=0):
    """Boxes (B, 4), views (B,), standing points (B, 2) of n people seen by the rig."""
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = grid.extent
    xy = rng.uniform([x0 + 0.5, y0 + 0.5], [x1 - 0.5, y1 - 0.5], size=(n_people, 2))
    offs = np.array([[dx, dy, z] for dx in (-0.25, 0.25) for dy in (-0.25, 0.25) for z in (0.0, 1.75)])
    boxes, views, sps = [], [], []
    for v, cam in enumerate(cameras):
        w, h = cam.image_size
        for p in xy:
            uv, front = cam.project(np.array([p[0], p[1], 0.0]) + offs, return_mask=True)
            if not front.all():
                continue
            b = np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])
            if b[2] < 0 or b[0] >= w or b[3] < 0 or b[1] >= h:
                continue
            sp = cam.project(np.array([[p[0], p[1], 0.0]]))[0]
            boxes.append(b); views.append(v); sps.append(sp)
    return np.array(boxes), np.array(views), np.array(sps)


def bench_cardboard(args):
    from mvbench.baseline.cardboard import build_cardboards
    cams, grid, what = wildtrack_like_rig()
    boxes, views, sps = people_boxes(cams, grid, args.people, args.seed)
    rng = np.random.default_rng(0)
    images = [rng.integers(0, 256, (c.image_size[1], c.image_size[0], 3), dtype=np.uint8) for c in cams]
    times = []
    for i in range(args.repeat + 2):
        t0 = time.perf_counter()
        cb = build_cardboards(cams, boxes, views, sps, images=images, rate=args.rate, grid=grid,
                              depth=args.depth, rng=i)
        times.append(time.perf_counter() - t0)
    times = np.array(times[2:]) * 1000
    area = float(np.sum((np.clip(boxes[:, 2], 0, 1920) - np.clip(boxes[:, 0], 0, 1920))
                        * (np.clip(boxes[:, 3], 0, 1080) - np.clip(boxes[:, 1], 0, 1080))))
    print(f"cardboard: {what}; {args.people} people -> {len(boxes)} boxes in {len(cams)} views, "
          f"{area / 1e6:.2f} Mpx of boxes, rate {args.rate}, depth={args.depth} -> {len(cb):,} points "
          f"({int(cb.kept.sum())} boxes kept)")
    print(f"cardboard: median {np.median(times):.1f} ms, min {times.min():.1f} ms, "
          f"max {times.max():.1f} ms over {args.repeat} runs (target < 50 ms)")


def bench_geometry(args):
    """How far the cardboards of true boxes lie from the true (camera-facing) person plane."""
    from mvbench.baseline.cardboard import build_cardboards
    cams, grid, what = wildtrack_like_rig()
    x0, x1, y0, y1 = grid.extent
    for depth in ("rows", "plane"):
        rng = np.random.default_rng(args.seed)  # the same people for both modes
        dmax, herr = [], []
        for v, cam in enumerate(cams):
            for _ in range(args.people):
                xy = rng.uniform([x0, y0], [x1, y1])
                h = rng.uniform(1.5, 1.95)
                n = xy - cam.center[:2]
                n /= np.linalg.norm(n)
                side = np.array([-n[1], n[0]])
                corners = np.array([[*(xy + s * 0.25 * side), z] for s in (-1, 1) for z in (0.0, h)])
                uv, front = cam.project(corners, return_mask=True)
                if not front.all():
                    continue
                box = np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])
                W, H = cam.image_size
                if box[0] < 0 or box[1] < 0 or box[2] > W or box[3] > H:
                    continue
                sp = cam.project(np.array([[xy[0], xy[1], 0.0]]))[0]
                cb = build_cardboards(cams, box[None], [v], sp[None], rate=1.0, grid=grid, depth=depth)
                if not cb.kept[0]:
                    continue
                dmax.append(np.abs((cb.xyz[:, :2] - xy) @ n).max())
                herr.append(abs(cb.height[0] / h - 1))
        dmax, herr = np.array(dmax) * 100, np.array(herr) * 100
        print(f"geometry ({what}), depth={depth}: {len(dmax)} camera-facing 0.5 m boards with true boxes; "
              f"largest point-to-plane distance per board: median {np.median(dmax):.1f} cm, "
              f"95th pct {np.percentile(dmax, 95):.1f} cm, max {dmax.max():.1f} cm; head height error "
              f"median {np.median(herr):.2f} %, max {herr.max():.2f} %")


def bench_detector(args):
    """2D recall / precision (IoU >= 0.5 against the annotated boxes) of the classical detector."""
    from mvbench.baseline.boxes import BackgroundDetector
    from mvbench.baseline.train import split_train_val
    from mvbench.datasets import load_dataset
    from mvbench.views.detections2d import box_iou
    ds = load_dataset(args.root)
    fit, _ = split_train_val(ds.split("train"), 0.1)
    t0 = time.perf_counter()
    det = BackgroundDetector(ds, fit)
    t_bg = time.perf_counter() - t0
    tp_r = n_gt = tp_p = n_det = 0
    t0 = time.perf_counter()
    frames = ds.split("test")[: args.frames]
    for f in frames:
        fb = det.frame(f)
        a = ds.annotations(f)
        for v in range(ds.n_views):
            gt = a.boxes[:, v][~np.isnan(a.boxes[:, v, 0])]
            d = fb.boxes[fb.views == v]
            n_gt += len(gt); n_det += len(d)
            if len(gt) and len(d):
                iou = box_iou(gt, d)
                tp_r += int((iou.max(1) >= 0.5).sum()); tp_p += int((iou.max(0) >= 0.5).sum())
    dt = time.perf_counter() - t0
    print(f"detector: classical background model on {ds.root.name}, {len(frames)} test frames: recall "
          f"{100 * tp_r / max(n_gt, 1):.1f} %, precision {100 * tp_p / max(n_det, 1):.1f} % at IoU 0.5 "
          f"({n_gt} annotated boxes, {n_det} detections); background model {t_bg:.1f} s, "
          f"{1000 * dt / len(frames):.0f} ms per frame")


def bench_recall_by_views(args):
    """Recall of a prediction file split by how many views have a box of the person."""
    from mvbench.datasets import load_dataset
    from mvbench.evaluation import evaluate
    from mvbench.evaluation.files.readers import read_detections
    ds = load_dataset(args.root)
    frames = ds.split("test")
    gt = ds.ground_truth("test")
    r = evaluate(gt, read_detections(args.pred, grid=ds.grid), frames=frames)
    hit = np.zeros(len(gt), bool)
    hit[r.matches["gt"].to_numpy()] = True
    views = np.empty(len(gt), int)
    for i, (f, pid) in enumerate(zip(gt["frame"], gt["id"])):
        a = ds.annotations(f)
        k = int(np.flatnonzero(a.ids == pid)[0])
        views[i] = int((~np.isnan(a.boxes[k, :, 0])).sum())
    parts = [f"{k} views: {hit[views == k].mean() * 100:.0f} % of {(views == k).sum()}"
             for k in range(1, ds.n_views + 1) if (views == k).any()]
    print(f"recall by views with a box ({args.pred}, MODA {r.metrics['MODA']:.1f}): " + "; ".join(parts))


def bench_inference(args):
    import torch
    if args.threads:
        torch.set_num_threads(args.threads)
    from mvbench.baseline.predict import Predictor
    from mvbench.datasets import load_dataset
    pred = Predictor.from_checkpoint(args.ckpt)
    ds = load_dataset(args.root)
    frames = ds.split("test")[: args.frames]
    pred.predict_frame(ds, frames[0])  # warm-up
    t0 = time.perf_counter()
    for f in frames:
        pred.predict_frame(ds, f)
    dt = time.perf_counter() - t0
    print(f"inference: torch threads {torch.get_num_threads()}, {len(frames)} frames of {ds.root.name} ({ds.n_views} views), config "
          f"{pred.config.get('name')}, {len(frames) / dt:.1f} frames/s ({1000 * dt / len(frames):.0f} ms/frame; "
          f"boxes, standing points, cardboards, pillars, network, decoding; target >= 5 frames/s)")


def bench_train_memory(args):
    import tempfile
    from mvbench.baseline.train import baseline_train
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        baseline_train(args.root, Path(tmp) / "run", config=args.config, epochs=1, max_frames=args.frames, threads=args.threads,
              no_appearance=args.no_appearance, standing=args.standing, quiet=True)
        dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"train-memory: config {args.config}, {args.frames} frames x 1 epoch of {args.root}: "
          f"peak RSS {peak / 1024:.0f} MiB (before training {before / 1024:.0f} MiB), {dt:.1f} s")


def main(argv=None):
    from mvbench.baseline.cardboard import DEPTH_MODES
    from mvbench.baseline.config import CONFIGS, DEFAULT_CONFIG
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    a = sub.add_parser("cardboard")
    a.add_argument("--people", type=int, default=25)
    a.add_argument("--rate", type=float, default=0.3)
    a.add_argument("--depth", default=DEPTH_MODES[0], choices=DEPTH_MODES)
    a.add_argument("--repeat", type=int, default=20)
    a.add_argument("--seed", type=int, default=0)
    g = sub.add_parser("geometry")
    g.add_argument("--people", type=int, default=100)
    g.add_argument("--seed", type=int, default=0)
    d = sub.add_parser("detector")
    d.add_argument("--root", required=True)
    d.add_argument("--frames", type=int, default=20)
    rv = sub.add_parser("recall-by-views")
    rv.add_argument("--root", required=True)
    rv.add_argument("--pred", required=True)
    b = sub.add_parser("inference")
    b.add_argument("--ckpt", required=True)
    b.add_argument("--root", default=str(REPO / "tests" / "data" / "wildtrack"))
    b.add_argument("--frames", type=int, default=20)
    b.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    c = sub.add_parser("train-memory")
    c.add_argument("--root", default=str(REPO / "tests" / "data" / "wildtrack"))
    c.add_argument("--config", default=DEFAULT_CONFIG, choices=list(CONFIGS))
    c.add_argument("--frames", type=int, default=8)
    c.add_argument("--threads", type=int, default=None)
    c.add_argument("--standing", default="bottom")
    c.add_argument("--no-appearance", action="store_true", default=True)
    args = ap.parse_args(argv)
    {"cardboard": bench_cardboard, "geometry": bench_geometry, "detector": bench_detector, "recall-by-views": bench_recall_by_views, "inference": bench_inference, "train-memory": bench_train_memory}[args.what](args)


if __name__ == "__main__":
    main()
