"""`mvbench info` as a Python function: the summary of a dataset folder or of a GMVD collection."""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError

#: ground sample spacing (m) of the area coverage of a camera subset
COVERAGE_STEP = 0.1
#: annotated frames whose people are projected into their boxes (:func:`boxes_agree`)
AGREE_FRAMES = 5
#: a box grown by this fraction of its width and height on each side still holds its person's
#: ground point; below :data:`AGREE_WARN` of the sampled boxes holding it, `info` warns
AGREE_MARGIN = 0.25
AGREE_WARN = 0.5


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
    s["boxes"] = boxes_agree(ds)
    s["warnings"] = _agreement_warnings(ds, s["boxes"])
    if cameras is not None:
        s["subset"] = subset_coverage(ds, cameras)
    return s


def boxes_agree(ds, n_frames: int = AGREE_FRAMES) -> dict:
    """How the grid agrees with the calibration, seen through the annotations: each annotated
    person's ground point (their positionID on the folder's grid, height 0) projected into every
    camera that has a box of them, on the first ``n_frames`` annotated frames; ``inside`` is the
    fraction of those boxes (grown by :data:`AGREE_MARGIN` of their size on each side) that hold
    the projection (None without any box). A grid whose origin or unit is off by a metre or more
    puts most of them outside (docs/datasets.md, "config.json")."""
    inside = total = 0
    frames = ds.frames[:n_frames]
    for f in frames:
        a = ds.annotations(f)
        pts = np.c_[ds.grid.pid_to_xy(a.pids).reshape(-1, 2), np.zeros(len(a.pids))]
        for v, cam in enumerate(ds.cameras):
            b = a.boxes[:, v]
            has = ~np.isnan(b[:, 0])
            if not has.any():
                continue
            uv, front = cam.project(pts[has], return_mask=True)
            b = b[has]
            w, h = AGREE_MARGIN * (b[:, 2] - b[:, 0]), AGREE_MARGIN * (b[:, 3] - b[:, 1])
            with np.errstate(invalid="ignore"):
                hit = front & (uv[:, 0] >= b[:, 0] - w) & (uv[:, 0] <= b[:, 2] + w) & \
                    (uv[:, 1] >= b[:, 1] - h) & (uv[:, 1] <= b[:, 3] + h)
            inside += int(hit.sum())
            total += int(has.sum())
    return {"inside": round(inside / total, 4) if total else None, "sampled": total, "frames": len(frames),
            "margin": AGREE_MARGIN}


def _agreement_warnings(ds, agree: dict) -> list[str]:
    """A warning where a config.json's grid and the calibration disagree (:func:`boxes_agree`):
    what the file's checks cannot see, an origin in another unit than the cell, say."""
    if ds.config is None or agree["inside"] is None or agree["sampled"] < 20 or agree["inside"] >= AGREE_WARN:
        return []
    return [f"{ds.config.path}: only {100 * agree['inside']:.0f} % of {agree['sampled']} annotated people's ground "
            f"points project into their boxes (a correct rig puts nearly all there): the grid does not sit where "
            f"the cameras see the people; check origin, grid_cell and the unit (write \"unit\")"]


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
