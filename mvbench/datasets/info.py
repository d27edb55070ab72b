"""`mvbench info` as a Python function: the summary of a dataset folder or of a GMVD collection."""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError

#: ground sample spacing (m) of the area coverage of a camera subset
COVERAGE_STEP = 0.1


def info(root, kind=None, split_files=None, cameras=None) -> dict:
    """Summary of a dataset folder (see Dataset.summary): kind, cameras, grid and area in metres,
    frames, splits, people; the same dict `mvbench info --json` prints. A collection (a folder with
    train_datapath.csv / test_datapath.csv, or ``split_files`` given) gives its scenes, configs,
    sequences, cameras and frames per split (mvbench.datasets.collection.collection_summary).
    ``cameras`` (a list: '1,3,5,7' or names, :func:`mvbench.datasets.cameras.parse_camera_list`)
    adds ``subset``: what those cameras see of the area and of the annotated people."""
    from mvbench.datasets import collection as coll
    if split_files or coll.looks_like_collection(root):
        if kind:
            raise UsageError("--kind applies to one dataset folder, not to a collection", root)
        c = coll.load_collection(root, split_files=split_files or None)
        s = coll.collection_summary(c)
        if cameras is not None:
            _collection_subsets(c, s, cameras)
        return s
    from mvbench.datasets.dataset import load_dataset
    ds = load_dataset(root, kind=kind)
    s = ds.summary()
    if cameras is not None:
        s["subset"] = subset_coverage(ds, cameras)
    return s


def _collection_subsets(c, s: dict, cameras) -> None:
    """Each sequence's ``subset`` (its dataset read: annotations and calibration): as numbers only
    where the sequences share one rig, as names present in each (the error names the sequence)."""
    from mvbench.datasets.collection import check_camera_list, sequence_error
    from mvbench.errors import MvbenchError

    check_camera_list(c, [q.name for q in c.sequences], cameras)
    for q, entry in zip(c.sequences, s["sequences"]):
        try:
            entry["subset"] = subset_coverage(q.dataset, cameras)
        except MvbenchError as e:
            raise sequence_error(e, q.name, q.root) from None


def subset_coverage(ds, cameras) -> dict:
    """What the cameras ``cameras`` (a list spec) see: the fraction of the ground area (cell
    centres every :data:`COVERAGE_STEP` m, on the ground plane, in front of the camera and inside
    its image) seen by >= 1 and >= 2 of them, and of the annotated people (every frame; a person is
    seen by a camera with a box of them) seen by >= 1, >= 2, and their per-person camera counts."""
    from mvbench.datasets.cameras import parse_camera_list
    idx = parse_camera_list(cameras, [c.name for c in ds.cameras])
    x0, x1, y0, y1 = ds.grid.extent
    xs = np.arange(x0 + COVERAGE_STEP / 2, x1, COVERAGE_STEP)
    ys = np.arange(y0 + COVERAGE_STEP / 2, y1, COVERAGE_STEP)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    pts = np.c_[gx.ravel(), gy.ravel(), np.zeros(gx.size)]
    area = np.zeros(len(pts), np.int64)
    for i in idx:
        cam = ds.cameras[i]
        area += cam.in_image(cam.project(pts))
    people = ds.view_counts("all", idx)
    n = max(len(people), 1)
    hist = np.bincount(people, minlength=len(idx) + 1)
    return {"cameras": [ds.cameras[i].name for i in idx], "numbers": [i + 1 for i in idx],
            "of": ds.n_views,
            "area": {"seen_by_1": round(float((area >= 1).mean()), 4), "seen_by_2": round(float((area >= 2).mean()), 4),
                     "step_m": COVERAGE_STEP},
            "people": {"total": int(len(people)), "seen_by_1": round(float((people >= 1).sum() / n), 4),
                       "seen_by_2": round(float((people >= 2).sum() / n), 4),
                       "mean_cameras": round(float(people.mean()), 3) if len(people) else None,
                       "by_count": [int(c) for c in hist]}}
