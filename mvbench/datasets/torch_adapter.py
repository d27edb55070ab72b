"""A torch ``Dataset`` over a mvbench Dataset: images, boxes and BEV targets per frame.

torch is imported here only (the 'baseline' extra).
"""
from __future__ import annotations

import numpy as np

from mvbench.grid import GroundGrid
from mvbench.datasets.heatmaps import stamp_gaussians


def gaussian_bev(xy: np.ndarray, grid: GroundGrid, sigma_cells: float = 2 ** 0.5, size: int = 17) -> np.ndarray:
    """Occupancy target (nx, ny) float32 on ``grid``: a peak-1 Gaussian of ``sigma_cells`` in a
    ``size``² window at the cell holding each ground position (metres) — the targets the MvCHM
    baseline trains on."""
    c = np.floor(grid.xy_to_cell(np.asarray(xy, dtype=np.float64).reshape(-1, 2), rounding=False) + 1e-9)
    c = c.astype(np.int64)
    return stamp_gaussians(c[:, 0], c[:, 1], grid.shape, sigma_cells, size)


def torch_dataset(ds, split: str = "train", bev_factor: int = 4, images: bool = True, image_scale: float = 1.0):
    """Wrap ``ds`` as a ``torch.utils.data.Dataset`` over the frames of ``split``.

    Each item is a dict: ``frame`` (int), ``images`` (V, 3, H, W) float32 in [0, 1] or None,
    ``boxes`` (list of (n_v, 4) float32 tensors, pixels at ``image_scale``), ``ids`` (n,),
    ``positions`` (n, 2) metres, ``bev`` (nx, ny) Gaussian target on the grid coarsened by
    ``bev_factor`` (4 → 10 cm on Wildtrack/MultiviewX).
    """
    from mvbench.extras import require

    require("the torch adapter (torch_dataset)", "torch")
    if images and ds.has_images:
        require("the torch adapter's images (torch_dataset(images=True))", "cv2", instead="images=False")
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
