"""A torch ``Dataset`` over a mvbench Dataset (or a GMVD collection): images, boxes and BEV targets
per frame, each on its own folder's grid and cameras.

torch is imported here only (the 'baseline' extra).
"""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError
from mvbench.grid import GroundGrid
from mvbench.datasets.heatmaps import stamp_gaussians


def gaussian_bev(xy: np.ndarray, grid: GroundGrid, sigma_cells: float = 2 ** 0.5, size: int = 17) -> np.ndarray:
    """Occupancy target (nx, ny) float32 on ``grid``: a peak-1 Gaussian of ``sigma_cells`` in a
    ``size``² window at the cell holding each ground position (metres) — the targets the MvCHM
    baseline trains on."""
    c = np.floor(grid.xy_to_cell(np.asarray(xy, dtype=np.float64).reshape(-1, 2), rounding=False) + 1e-9)
    c = c.astype(np.int64)
    return stamp_gaussians(c[:, 0], c[:, 1], grid.shape, sigma_cells, size)


def bev_grid_of(ds, bev_factor: int) -> GroundGrid:
    """``ds.grid`` coarsened by ``bev_factor``; a UsageError naming the folder when it does not divide."""
    try:
        return ds.grid.coarsen(bev_factor)
    except UsageError as e:
        raise UsageError(f"{e.detail} (bev_factor must divide the grid's {ds.grid.nx} x {ds.grid.ny} cells)",
                         ds.root) from None


def _folders(source, split: str, cameras=None) -> tuple[dict, list[tuple[str | None, int]]]:
    """({sequence name or None: Dataset}, [(name, frame)]) of every frame the adapter serves, each
    folder seen by ``cameras`` when given."""
    from mvbench.datasets.collection import Collection, check_camera_list, sequence_error
    from mvbench.errors import MvbenchError
    if isinstance(source, Collection):
        frames = source.split_frames(split)
        if cameras is not None:
            check_camera_list(source, list(frames), cameras)       # numbers only on one rig
        folders = {}
        for name in frames:
            d = source.sequence(name).dataset
            try:
                folders[name] = d if cameras is None else d.with_cameras(cameras)
            except MvbenchError as e:
                raise sequence_error(e, name, d.root) from None
        return folders, [(name, f) for name, fr in frames.items() for f in fr]
    return ({None: source if cameras is None else source.with_cameras(cameras)},
            [(None, f) for f in source.split(split)])


def torch_dataset(ds, split: str = "train", bev_factor: int = 4, images: bool = True, image_scale: float = 1.0,
                  cameras=None):
    """Wrap ``ds`` as a ``torch.utils.data.Dataset`` over the frames of ``split``.

    ``ds`` is a Dataset (its frames of ``split``) or a Collection (each sequence's frames of
    ``split`` by its split files, sequences in collection order). Each item is a dict: ``sequence``
    (the sequence's name; None for a Dataset), ``frame`` (int), ``images`` (V, 3, H, W) float32 in
    [0, 1] or None, ``boxes`` (list of V (n_v, 4) float32 tensors, pixels at ``image_scale``),
    ``ids`` (n,), ``positions`` (n, 2) metres in the folder's world frame, ``bev`` (nx, ny)
    Gaussian target on the folder's own grid (its config.json's, where it has one) coarsened by
    ``bev_factor`` (4 → 10 cm on 2.5 cm grids). V and the BEV shape are each folder's own, so the
    items of a collection's sequences may differ in size; ``.bev_grids`` maps each sequence name
    (None for a Dataset) to its BEV grid. ``cameras`` ('1,3,5,7' or names): only those views,
    renumbered 0..k-1 in the order given (``images`` and ``boxes`` have k entries; ``positions``
    and ``bev`` stay every annotated person); ``.cameras`` records their names. On a collection,
    as ``eval --cameras`` takes them: names in every sequence of the split, numbers only where
    all of them have the same rig (a sequence that lacks a name is named in the error).
    """
    from mvbench.extras import require

    require("the torch adapter (torch_dataset)", "torch")
    folders, items = _folders(ds, split, cameras)
    if images and any(d.has_images for d in folders.values()):
        require("the torch adapter's images (torch_dataset(images=True))", "cv2", instead="images=False")
    import torch
    from torch.utils.data import Dataset as TorchDataset

    bev_grids = {name: bev_grid_of(d, bev_factor) for name, d in folders.items()}

    def load(d, f):
        arr = []
        for v in range(d.n_views):
            im = d.load_image(f, v)
            if image_scale != 1.0:
                import cv2
                im = cv2.resize(im, None, fx=image_scale, fy=image_scale, interpolation=cv2.INTER_AREA)
            arr.append(im)
        return torch.from_numpy(np.stack(arr)).permute(0, 3, 1, 2).float() / 255.0

    class _Frames(TorchDataset):
        def __len__(self):
            return len(items)

        def __getitem__(self, i):
            name, f = items[i]
            d = folders[name]
            a = d.annotations(f)
            keep = a.visible
            xy = d.grid.pid_to_xy(a.pids[keep]).reshape(-1, 2)
            boxes = []
            for v in range(d.n_views):
                b = a.boxes[keep, v]
                boxes.append(torch.from_numpy((b[~np.isnan(b[:, 0])] * image_scale).astype(np.float32)))
            return {"sequence": name, "frame": f, "images": load(d, f) if images and d.has_images else None,
                    "boxes": boxes, "ids": torch.from_numpy(a.ids[keep]), "positions": torch.from_numpy(xy),
                    "bev": torch.from_numpy(gaussian_bev(xy, bev_grids[name]))}

    out = _Frames()
    out.bev_grids = bev_grids
    out.cameras = {name: [c.name for c in d.cameras] for name, d in folders.items()}
    return out
