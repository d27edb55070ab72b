"""Where the baseline's 2D boxes come from: annotations (an oracle with a noise model), a
detections file, or a weight-free classical detector for static cameras.

Every source yields, per frame, a :class:`FrameBoxes`: boxes (B, 4) pixels of the dataset's own
images, views (B,), scores (B,) and ``truth_xy`` (B, 2) metres (the annotated person a box
belongs to; NaN for false boxes and boxes of unknown origin), used for oracle standing points
and to train the learned standing-point regressor.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mvbench.errors import UsageError


@dataclass
class FrameBoxes:
    boxes: np.ndarray
    views: np.ndarray
    scores: np.ndarray
    truth_xy: np.ndarray

    def __len__(self) -> int:
        return len(self.boxes)

    @classmethod
    def empty(cls) -> "FrameBoxes":
        return cls(np.zeros((0, 4)), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2)))


@dataclass(frozen=True)
class OracleNoise:
    """The annotation oracle's noise (:func:`mvbench.views.detections2d.detections_from_annotations`):
    each box edge moves by N(0, ``jitter``²) pixels, a box is missed with probability ``miss``,
    each true box spawns a false box with probability ``false``."""

    jitter: float = 0.0
    miss: float = 0.0
    false: float = 0.0


def oracle_boxes(ds, frame: int, noise: OracleNoise = OracleNoise(), seed: int = 0) -> FrameBoxes:
    """A frame's annotated boxes with seeded noise (plus the boxes of the people outside the
    area on "+" datasets: a real detector sees them too); truth_xy = the annotated ground
    position (NaN for false boxes)."""
    from mvbench.views.detections2d import detections_from_annotations
    outside = bool(ds.has_outside)
    df = detections_from_annotations(ds, frames=[frame], outside=outside, jitter=noise.jitter, miss=noise.miss,
                                     false=noise.false, seed=seed, with_source=True)
    a = ds.annotations(frame)
    xy_of = {("inside", k): v for k, v in zip(a.ids.tolist(), ds.grid.pid_to_xy(a.pids).reshape(-1, 2).tolist())}
    if outside:
        xy_of.update({("outside", int(o.id)): list(map(float, o.xy)) for o in ds.outside(frame) or ()})
    truth = np.full((len(df), 2), np.nan)
    for i, (src, pid) in enumerate(zip(df["source"].tolist(), df["person"].tolist())):
        xy = xy_of.get((src, int(pid)))
        if xy is not None:
            truth[i] = xy
    return FrameBoxes(df[["xmin", "ymin", "xmax", "ymax"]].to_numpy(np.float64),
                      df["view"].to_numpy(np.int64), df["score"].to_numpy(np.float64), truth)


class DetectionsFile:
    """Boxes from a per-view 2D detection file (CSV / JSON / COCO, see mvbench.views.detections2d),
    keeping those with score >= ``min_score``. truth_xy is unknown (NaN)."""

    def __init__(self, path, n_views: int, min_score: float = 0.3, view_ids=None):
        from mvbench.fileio import check_readable
        from mvbench.views.detections2d import read_detections2d
        self.path = check_readable(path, "2D detections file (--boxes)")
        df = read_detections2d(path, n_views=n_views)
        df = df[df["score"] >= min_score]
        if view_ids is not None:        # a camera subset: the file numbers the rig's views
            slot = {int(v): i for i, v in enumerate(view_ids)}
            df = df[df["view"].isin(list(slot))].assign(view=lambda d: d["view"].map(slot).astype(np.int64))
        self._by_frame = {int(f): g for f, g in df.groupby("frame")}

    def frame(self, frame: int) -> FrameBoxes:
        g = self._by_frame.get(int(frame))
        if g is None:
            return FrameBoxes.empty()
        return FrameBoxes(g[["xmin", "ymin", "xmax", "ymax"]].to_numpy(np.float64), g["view"].to_numpy(np.int64),
                          g["score"].to_numpy(np.float64), np.full((len(g), 2), np.nan))


class BackgroundDetector:
    """A classical detector for static cameras, with no learned weights.

    Per view, the background is the per-pixel median of ``n_background`` frames spread over the
    given frames; a pixel is foreground when its largest channel difference exceeds
    ``threshold`` (0-255). The mask is opened / closed, and each connected blob whose height is
    at least ``min_height`` pixels and whose aspect (h / w) is within ``aspect`` becomes a box
    (score = the blob's fill ratio). Merged crowds give one box per blob: this is a weak
    detector by design (it exercises the pipeline on raw images without downloads).
    """

    def __init__(self, ds, frames, n_background: int = 25, threshold: float = 30.0,
                 min_height: float = 20.0, aspect=(1.0, 6.0), min_fill: float = 0.3):
        if not ds.has_images:
            raise UsageError("the classical detector needs images", ds.root / "Image_subsets",
                             hint="use --boxes oracle on annotation-only datasets")
        import cv2  # noqa: F401  (fail early when OpenCV is missing)
        self.ds = ds
        self.threshold = float(threshold)
        self.min_height = float(min_height)
        self.aspect = aspect
        self.min_fill = float(min_fill)
        frames = list(frames)
        pick = [frames[int(i)] for i in np.linspace(0, len(frames) - 1, min(n_background, len(frames)))]
        self.background = []
        for v in range(ds.n_views):
            stack = [ds.load_image(f, v) for f in pick if ds.image_path(f, v) is not None]
            if not stack:
                raise UsageError(f"no images of view {v} for the background model", ds.root)
            self.background.append(np.median(np.stack(stack), axis=0).astype(np.int16))

    def detect(self, image: np.ndarray, view: int) -> tuple[np.ndarray, np.ndarray]:
        """Boxes (k, 4) and scores (k,) in one RGB image of ``view``."""
        import cv2
        diff = np.abs(image.astype(np.int16) - self.background[view]).max(axis=2)
        mask = (diff > self.threshold).astype(np.uint8)
        k = np.ones((3, 3), np.uint8)
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((7, 3), np.uint8))
        n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        x, y, w, h, area = (stats[1:, i].astype(np.float64) for i in range(5))
        fill = area / np.maximum(w * h, 1)
        ok = (h >= self.min_height) & (h / np.maximum(w, 1) >= self.aspect[0]) & \
             (h / np.maximum(w, 1) <= self.aspect[1]) & (fill >= self.min_fill)
        boxes = np.stack([x, y, x + w, y + h], axis=1)[ok]
        return boxes, fill[ok]

    def frame(self, frame: int) -> FrameBoxes:
        bs, vs, ss = [], [], []
        for v in range(self.ds.n_views):
            if self.ds.image_path(frame, v) is None:
                continue
            b, s = self.detect(self.ds.load_image(frame, v), v)
            bs.append(b); ss.append(s); vs.append(np.full(len(b), v, np.int64))
        if not bs:
            return FrameBoxes.empty()
        boxes = np.concatenate(bs)
        return FrameBoxes(boxes, np.concatenate(vs), np.concatenate(ss), np.full((len(boxes), 2), np.nan))


def match_truth(ds, frame: int, fb: FrameBoxes, min_iou: float = 0.5) -> FrameBoxes:
    """Fill ``truth_xy`` of boxes from a file or detector with the annotated person whose box in
    that view overlaps best (IoU >= ``min_iou``); used to train standing points on such boxes."""
    from mvbench.views.detections2d import box_iou
    a = ds.annotations(frame)
    xy = ds.grid.pid_to_xy(a.pids).reshape(-1, 2)
    truth = np.full((len(fb), 2), np.nan)
    for v in np.unique(fb.views):
        j = np.flatnonzero(fb.views == v)
        has = ~np.isnan(a.boxes[:, v, 0])
        if not has.any():
            continue
        iou = box_iou(fb.boxes[j], a.boxes[has, v])
        best = iou.argmax(axis=1)
        good = iou[np.arange(len(j)), best] >= min_iou
        truth[j[good]] = xy[np.flatnonzero(has)[best[good]]]
    return FrameBoxes(fb.boxes, fb.views, fb.scores, truth)
