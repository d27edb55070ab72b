"""The ground truth of ``mvbench eval``: a dataset's annotations (--dataset / --root) or a gt.txt (--gt)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from mvbench.errors import FormatError, UsageError
from mvbench.evaluation.files.frameset import distinct


@dataclass
class GroundTruth:
    """GT table in metres (a DataFrame or column arrays) + grid + the split's frames."""

    df: object
    grid: object
    kind: str | None
    split_frames: list[int] | None       # frames of the split (strict scoring; frame conversion)
    info: dict
    views: object = None                 # per GT row: how many of the listed cameras have its box
    cameras: list | None = None          # the listed cameras (Camera objects), with views


def load_ground_truth(dataset: str | None, root: str | None, gt: str | None, split: str | None,
                      gt_format: str = "mvdet", compat: str = "strict",
                      warn: Callable[[str], None] | None = None, views: str | None = None) -> GroundTruth:
    """GT table in metres + grid + split frames, from --dataset/--root and/or --gt. ``views``
    ('' = every camera, else a --cameras list): also count, per GT row, the listed cameras
    that have a box of the person (the annotations' per-view boxes: a dataset, not a GT file)."""
    if gt is None:
        if dataset is None and root is None:
            raise UsageError("no ground truth: pass --dataset NAME, --root PATH or --gt FILE")
        return _from_dataset(dataset, root, split or "test", compat, views)
    if views is not None:
        raise UsageError("--by-views / --gt-visible-in need the annotations' per-view boxes, which a GT file "
                         "does not have", gt, hint="score against the dataset: --root PATH (or --dataset NAME) "
                                                   "without --gt")
    return _from_file(dataset, root, gt, split, gt_format, warn)


def _from_dataset(dataset, root, split: str, compat: str, views: str | None = None) -> GroundTruth:
    from mvbench.datasets import find_dataset_root, load_dataset

    r = find_dataset_root(dataset, root) if dataset else Path(root)
    ds = load_dataset(r, kind=_kind_arg(dataset))
    sf = ds.split(split)
    df = ds.ground_truth("all" if compat != "strict" else split)
    info = {"dataset": ds.kind, "root": str(r), "sha256": ds.annotations_sha256,
            "split": split, "n_points": int(len(df))}
    G = GroundTruth(df, ds.grid, ds.kind, sf, info)
    if views is not None:
        from mvbench.datasets.cameras import parse_camera_list
        names = [c.name for c in ds.cameras]
        cams = parse_camera_list(views, names) if views else tuple(range(len(names)))
        G.views = ds.view_counts("all" if compat != "strict" else split, cams)
        G.cameras = [ds.cameras[i] for i in cams]
        info["cameras"] = [names[i] for i in cams]
    return G


def _from_file(dataset, root, gt, split, gt_format, warn) -> GroundTruth:
    from mvbench.evaluation.files.layouts import resolve_layout
    from mvbench.evaluation.files.readers import read_raw, to_table
    from mvbench.fileio import sha256_file

    split_given = split is not None
    split = split or "test"
    ds = None
    if root is not None:                # the datasets package only when a dataset is named
        from mvbench.datasets import load_dataset
        ds = load_dataset(Path(root), kind=_kind_arg(dataset))
        kind, grid = ds.kind, ds.grid
    elif dataset is not None:
        from mvbench.datasets.kinds import grid_for
        kind = dataset.lower()
        grid = grid_for(kind)
    else:
        kind, grid = None, None
    lay = resolve_layout(gt_format or "mvdet", gt)
    raw = read_raw(gt, lay)
    if len(raw) == 0:
        raise FormatError("the ground-truth file holds no points", gt,
                          hint="an empty GT cannot score anything; check the path (or use --dataset's annotations)")
    if kind is not None:
        from mvbench.datasets import standard_split
        sf = ds.split(split) if ds is not None else standard_split(kind, None, split)
    else:
        if split_given and split != "all":
            raise UsageError(f"--split {split} needs --dataset or --root to know the split",
                             hint="without them every frame of the GT file is scored")
        sf = None
    df = to_table(raw, lay, grid, sf)
    if grid is not None:
        from mvbench.evaluation.files.checks import check_area, check_spread
        check_spread(df, raw, lay, grid, "GT points", sf)
        check_area(df, raw, lay, grid, "GT points", sf, warn)
    if sf is None:
        sf = distinct(df["frame"]).tolist()
        split = "all frames of the GT file"
    info = {"path": str(gt), "sha256": sha256_file(gt), "format": lay.name, "layout": lay.describe(),
            "n_points": int(len(df["frame"])), "split": split}
    if kind is not None:
        info["dataset"] = kind
    return GroundTruth(df, grid, kind, list(sf), info)


def _kind_arg(dataset):
    """``--dataset NAME`` as a kind of the registry, or None (a folder name the loader detects)."""
    from mvbench.datasets.kinds import KINDS

    if dataset is None:
        return None
    d = dataset.lower()
    return d if d in KINDS else None
