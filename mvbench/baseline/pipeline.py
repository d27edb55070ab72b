"""The per-frame data pipeline of the baseline: boxes -> standing points -> cardboards ->
pillar features (+ Gaussian targets), batching, the seeds of the box noise, one frame's heatmap.

Shared by training, validation and prediction, so that all three see a frame the same way.
"""
from __future__ import annotations

import numpy as np

from mvbench.baseline.boxes import BackgroundDetector, DetectionsFile, FrameBoxes, OracleNoise, match_truth, oracle_boxes
from mvbench.baseline.cardboard import build_cardboards
from mvbench.baseline.config import REFERENCE_ROWS
from mvbench.baseline.pillars import PillarGrid, pillarise
from mvbench.baseline.targets import gaussian_targets
from mvbench.errors import UsageError
from mvbench.views.standing import StandingRegressor, standing_points


def pillar_grid_of(ds, cfg: dict) -> PillarGrid:
    """The pillar grid over ``ds``'s area (its own grid) at the config's pillar size; a UsageError
    naming the folder when the pillars do not tile it."""
    try:
        return PillarGrid.from_ground_grid(ds.grid, cfg["pillar"], tuple(cfg["z_range"]))
    except UsageError as e:
        raise UsageError(f"{e.detail} of this folder's grid", ds.root,
                         hint="the area must be a whole number of pillars: 0.1 m in the 'paper' config, 0.2 m in "
                              "'cpu' and 'tiny'; fix the grid in config.json or pick another config") from None


class FramePipeline:
    """Boxes -> standing points -> cardboards -> pillar features (+ targets) for one frame."""

    def __init__(self, ds, cfg: dict, regressor: StandingRegressor | None = None, detector_frames=None):
        self.ds = ds
        self.cfg = cfg
        self.regressor = regressor
        self.pgrid = pillar_grid_of(ds, cfg)
        # the config's pitch and jitter are in pixels of a REFERENCE_ROWS-row image; scale them to this dataset's
        res = ds.cameras[0].image_size[1] / REFERENCE_ROWS
        self.noise = OracleNoise(**{**cfg["noise"], "jitter": float(cfg["noise"]["jitter"]) * res})
        self.pitch = max(1.0, float(cfg["pitch"]) * res)
        self._images: dict = {}
        src = cfg["boxes"]
        self._source = None
        if src == "classical":
            self._source = BackgroundDetector(ds, detector_frames if detector_frames is not None else ds.frames)
        elif src != "oracle":
            self._source = DetectionsFile(src, len(ds.rig_names), cfg["min_score"], ds.view_ids)
        if cfg["appearance"] and not ds.has_images:
            raise UsageError("this dataset has no images, so appearance features are impossible", ds.root,
                             hint="pass --no-appearance (geometry only)")

    def boxes(self, frame: int, seed: int) -> FrameBoxes:
        if self._source is None:
            return oracle_boxes(self.ds, frame, self.noise, seed)
        fb = self._source.frame(frame)
        return match_truth(self.ds, frame, fb) if self.cfg["standing"] == "oracle" else fb

    def images(self, frame: int):
        """Per-view RGB images of a frame, resized by 1 / pitch and cached (appearance only)."""
        if not self.cfg["appearance"]:
            return None
        key = int(frame)
        if key not in self._images:
            import cv2
            imgs = []
            for v in range(self.ds.n_views):
                if self.ds.image_path(frame, v) is None:
                    imgs.append(None)
                    continue
                img = self.ds.load_image(frame, v)
                s = 1.0 / self.pitch
                if s < 1:
                    img = cv2.resize(img, (max(1, round(img.shape[1] * s)), max(1, round(img.shape[0] * s))),
                                     interpolation=cv2.INTER_AREA)
                imgs.append(img)
            if len(self._images) > 2000:
                self._images.clear()
            self._images[key] = imgs
        return self._images[key]

    def sample(self, frame: int, box_seed: int, rng_seed, with_target: bool = True):
        """(Pillars, target (nx, ny) or None, FrameBoxes) of one frame."""
        cfg = self.cfg
        fb = self.boxes(frame, box_seed)
        sp = standing_points(cfg["standing"], self.ds.cameras, fb, self.regressor)
        rng = np.random.default_rng(rng_seed)
        cb = build_cardboards(self.ds.cameras, fb.boxes, fb.views, sp, images=self.images(frame),
                              rate=float(cfg["sample_rate"]), height=cfg["height"], pitch=self.pitch,
                              grid=self.ds.grid, depth=cfg["depth"], rng=rng)
        pil = pillarise(cb.xyz, cb.rgb, self.pgrid, int(cfg["max_points"]), bool(cfg["appearance"]), rng)
        target = None
        if with_target:
            gt = self.ds.ground_truth([frame])
            target = gaussian_targets(gt[["x", "y"]].to_numpy(), self.pgrid, cfg["sigma"], cfg["kernel"])
        return pil, target, fb


def collate(pillars, n_cells: int):
    """Batch of Pillars -> (features (M, D), index (M,) with batch offsets) torch tensors."""
    import torch
    feats = torch.from_numpy(np.concatenate([p.features for p in pillars]))
    index = torch.from_numpy(np.concatenate([p.index + b * n_cells for b, p in enumerate(pillars)]))
    return feats, index


def box_seed(seed: int, epoch: int | str) -> int:
    """Seed of the oracle's box noise: a different draw each epoch, fixed for validation and test."""
    return int(seed) * 100_000 + {"val": 99_998, "test": 99_999}.get(epoch, epoch)


def point_seed(seed: int, split: str, frame: int) -> list[int]:
    """Seed of a frame's point sampling for validation ('val') or prediction ('test'); training
    epoch e uses [seed, e, frame]."""
    return [int(seed), {"val": 10**6, "test": 10**7}[split], int(frame)]


def heatmap(model, pipe: FramePipeline, frame: int, box_seed_: int, rng_seed, dev) -> np.ndarray:
    """Sigmoid heatmap (nx, ny) of one frame (the model must be in eval mode; no gradients)."""
    import torch
    pil, _, _ = pipe.sample(frame, box_seed_, rng_seed, with_target=False)
    feats, index = collate([pil], pipe.pgrid.n_cells)
    with torch.no_grad():
        return torch.sigmoid(model(feats.to(dev), index.to(dev), 1, pipe.pgrid.shape))[0].cpu().numpy()
