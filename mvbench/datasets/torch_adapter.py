"""A torch ``Dataset`` over a mvbench Dataset: images, boxes and BEV targets per frame.

torch is imported here only (the 'baseline' extra).
"""
from __future__ import annotations

import numpy as np

from ..grid import GroundGrid


def gaussian_bev(xy: np.ndarray, grid: GroundGrid, sigma_cells: float = 2 ** 0.5, radius: int = 8) -> np.ndarray:
    """Occupancy target (nx, ny) float32 on ``grid``: a Gaussian of ``sigma_cells`` (peak 1) at
    each ground position (metres), combined by max, truncated to a (2·radius+1)² window."""
    out = np.zeros(grid.shape, dtype=np.float32)
    if len(xy) == 0:
        return out
    c = grid.xy_to_cell(xy, rounding=False)
    ci = np.floor(c + 0.5).astype(np.int64)  # nearest cell
    off = np.arange(-radius, radius + 1)
    for (cx, cy), (fx, fy) in zip(ci, c):
        xs, ys = cx + off, cy + off
        kx, ky = (xs >= 0) & (xs < grid.nx), (ys >= 0) & (ys < grid.ny)
        if not kx.any() or not ky.any():
            continue
        g = np.exp(-((xs[kx, None] - fx) ** 2 + (ys[None, ky] - fy) ** 2) / (2 * sigma_cells ** 2))
        sub = out[np.ix_(xs[kx], ys[ky])]
        np.maximum(sub, g.astype(np.float32), out=sub)
        out[np.ix_(xs[kx], ys[ky])] = sub
    return out


def torch_dataset(ds, split: str = "train", bev_factor: int = 4, images: bool = True, image_scale: float = 1.0):
    """Wrap ``ds`` as a ``torch.utils.data.Dataset`` over the frames of ``split``.

    Each item is a dict: ``frame`` (int), ``images`` (V, 3, H, W) float32 in [0, 1] or None,
    ``boxes`` (list of (n_v, 4) float32 tensors, pixels at ``image_scale``), ``ids`` (n,),
    ``positions`` (n, 2) metres, ``bev`` (nx, ny) Gaussian target on the grid coarsened by
    ``bev_factor`` (4 → 10 cm on Wildtrack/MultiviewX).
    """
    import torch
    from torch.utils.data import Dataset as TorchDataset

    bev_grid = ds.grid.coarsen(bev_factor)
    frames = ds.split(split)

    class _Frames(TorchDataset):
        def __len__(self):
            return len(frames)

        def __getitem__(self, i):
            f = frames[i]
            a = ds.annotations(f)
            keep = a.visible
            xy = ds.grid.pid_to_xy(a.pids[keep]).reshape(-1, 2)
            imgs = None
            if images and ds.has_images:
                arr = []
                for v in range(ds.n_views):
                    im = ds.load_image(f, v)
                    if image_scale != 1.0:
                        import cv2
                        im = cv2.resize(im, None, fx=image_scale, fy=image_scale, interpolation=cv2.INTER_AREA)
                    arr.append(im)
                imgs = torch.from_numpy(np.stack(arr)).permute(0, 3, 1, 2).float() / 255.0
            boxes = []
            for v in range(ds.n_views):
                b = a.boxes[keep, v]
                boxes.append(torch.from_numpy((b[~np.isnan(b[:, 0])] * image_scale).astype(np.float32)))
            return {"frame": f, "images": imgs, "boxes": boxes, "ids": torch.from_numpy(a.ids[keep]),
                    "positions": torch.from_numpy(xy), "bev": torch.from_numpy(gaussian_bev(xy, bev_grid))}

    return _Frames()
