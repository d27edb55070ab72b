"""The Dataset object: cameras, grid, frames, splits, people, outside people, images, ground truth."""
from __future__ import annotations

import os
import re
from functools import cached_property
from pathlib import Path

import numpy as np

from mvbench.errors import DataError, UsageError
from mvbench.geometry import Camera
from mvbench.grid import GroundGrid
from mvbench.datasets.annotations import FrameAnnotations, load_json, read_frames, read_outside
from mvbench.datasets import config as rig_config
from mvbench.datasets.kinds import ANNOTATIONS_DIR, KINDS, OUTSIDE_DIR, OUTSIDE_SUFFIXES, get_kind, outside_suffix_of
from mvbench.datasets.layout import (PARTIAL_MARKER, SYNTH_MARKER, detect_kind, image_size_of, load_cameras,
                                     camera_names, outside_files, standard_split)
from mvbench.datasets.records import Box, OutsidePerson, Person

_IMAGE_EXT = (".png", ".jpg", ".jpeg")


class Dataset:
    """A Wildtrack / MultiviewX (+) layout folder read in place (its grid from config.json when it has one).
    Frames keep the dataset's own numbers."""

    def __init__(self, root: Path, kind: str, cameras: list[Camera], grid: GroundGrid,
                 annotations: dict[int, FrameAnnotations], outside_files: dict[int, Path],
                 image_offset: int, synthetic: dict | None, config: rig_config.RigConfig | None = None):
        self.root = root
        self.kind = kind
        self.cameras = cameras
        self.grid = grid
        self._ann = annotations
        self._outside_files = outside_files
        self.image_offset = image_offset
        self.synthetic = synthetic
        #: the folder's config.json, checked (None without one): grid, unit and the rule that decided it
        self.config = config
        #: frame -> its annotation file
        self.annotation_files: dict[int, Path] = {}
        #: a camera subset (:meth:`with_cameras`): the folder's 0-based indices of its views (None: all)
        self.view_ids: tuple[int, ...] | None = None
        #: the names of the folder's cameras, all of them (a subset's rig)
        self.rig_names: list[str] = [c.name for c in cameras]

    def __repr__(self) -> str:
        return f"Dataset({str(self.root)!r}, kind={self.kind!r}, views={self.n_views}, frames={len(self.frames)})"

    # ---- structure -------------------------------------------------------------------
    @property
    def n_views(self) -> int:
        return len(self.cameras)

    def with_cameras(self, cameras) -> "Dataset":
        """The folder seen by a subset of its cameras: ``cameras`` a list spec ('1,3,5,7', names;
        :func:`mvbench.datasets.cameras.parse_camera_list`) or 0-based indices (a tuple of ints).
        Views are renumbered 0..k-1 in the order given; the boxes, images and outside people are
        those views' only; the ground truth stays the rig's (a person counts when any camera of
        the folder has a box: the field's convention; ``view_counts`` tells who the subset sees)."""
        import copy

        from mvbench.datasets.cameras import parse_camera_list
        mine = list(self.view_ids) if self.view_ids is not None else list(range(self.n_views))
        if isinstance(cameras, tuple) and all(isinstance(i, int) for i in cameras):
            cameras = [i + 1 for i in cameras]          # checked as 1-based numbers, like any list
        idx = list(parse_camera_list(cameras, [c.name for c in self.cameras]))
        sub = copy.copy(self)
        sub.cameras = [self.cameras[i] for i in idx]
        sub.view_ids = tuple(mine[i] for i in idx)
        sub._ann = {f: a.with_views(idx) for f, a in self._ann.items()}
        sub.__dict__.pop("_images", None)
        sub.__dict__.pop("frames", None)
        return sub

    @property
    def camera_record(self) -> dict:
        """What a run records about its cameras: names, 1-based numbers in the folder, the rig's count."""
        ids = self.view_ids if self.view_ids is not None else tuple(range(self.n_views))
        return {"names": [c.name for c in self.cameras], "numbers": [i + 1 for i in ids],
                "of": len(self.rig_names), "rig": list(self.rig_names)}

    @cached_property
    def frames(self) -> list[int]:
        return sorted(self._ann)

    @property
    def frame_rate(self) -> float:
        """Frames per second of the frame numbers: config.json's ``frame_rate`` when it gives one,
        else the layout family's (Wildtrack 10, MultiviewX 2); the tracker's default rate."""
        if self.config is not None and self.config.frame_rate is not None:
            return self.config.frame_rate
        return get_kind(self.kind).frame_rate

    def split(self, name: str = "test") -> list[int]:
        """Frame numbers of 'train', 'test' (the field's: last 10 % of frames) or 'all'."""
        return standard_split(self.kind, self.frames, name)

    def _frames_of(self, split) -> list[int]:
        if split is None or isinstance(split, str):
            return self.split(split or "all")
        return [int(f) for f in split]

    def annotations(self, frame: int) -> FrameAnnotations:
        try:
            return self._ann[int(frame)]
        except KeyError:
            raise UsageError(f"frame {frame} is not annotated in this dataset", self.root,
                             hint=f"frames run {self.frames[0]}..{self.frames[-1]}" if self.frames else None)

    # ---- people ----------------------------------------------------------------------
    def people(self, frame: int) -> list[Person]:
        """Annotated people of a frame, with world xy in metres and a Box or None per view."""
        a = self.annotations(frame)
        xy = self.grid.pid_to_xy(a.pids)
        out = []
        for i in range(len(a.ids)):
            boxes = tuple(None if np.isnan(b[0]) else Box(*map(float, b)) for b in a.boxes[i])
            out.append(Person(int(a.ids[i]), int(a.pids[i]), xy[i], boxes))
        return out

    @property
    def outside_frames(self) -> list[int]:
        """The frames that have an outside-the-area file (sorted; a "+" set may annotate a subset)."""
        return sorted(self._outside_files)

    def outside(self, frame: int) -> list[OutsidePerson] | None:
        """People outside the area of a frame with an outside file ([] when it lists nobody);
        None for a frame without one: nobody looked there, which is not "nobody outside"."""
        path = self._outside_files.get(int(frame))
        if path is None:
            return None
        out = []
        # Wildtrack+ *_all.json files write centimetres, MultiviewX+ *_outside.json metres
        unit = OUTSIDE_SUFFIXES[outside_suffix_of(path.name)]
        ids = self.view_ids if self.view_ids is not None else range(self.n_views)
        for p in read_outside(path, len(self.rig_names), unit):
            pts = [w for w in p["world_points"] if w is not None]
            out.append(OutsidePerson(p["id"], np.mean(pts, axis=0)[:2],
                                     tuple(None if p["boxes"][v] is None else Box(*p["boxes"][v]) for v in ids),
                                     tuple(p["standing_points"][v] for v in ids),
                                     tuple(p["world_points"][v] for v in ids)))
        return out

    @cached_property
    def annotations_sha256(self) -> str:
        """One sha256 of annotations_positions/*.json: each file's name and hash, by name (the
        hashes of the bytes read when loading, so no file is read twice)."""
        import hashlib

        h = hashlib.sha256()
        for f, p in sorted(self.annotation_files.items(), key=lambda kv: kv[1].name):
            h.update(f"{p.name} {self._ann[f].sha256}\n".encode())
        return h.hexdigest()

    @property
    def has_outside(self) -> bool:
        return bool(self._outside_files)

    def ground_truth(self, split="all") -> "pd.DataFrame":
        """DataFrame[frame, x, y, id] in metres, as the field builds gt.txt: a person counts when at
        least one view has a box. ``split``: 'train', 'test', 'all' or a list of frames."""
        import pandas as pd
        return pd.DataFrame(self.ground_truth_columns(split))

    def ground_truth_columns(self, split="all") -> dict[str, np.ndarray]:
        """:meth:`ground_truth` as its columns (frame, x, y, id), without pandas."""
        frames = self._frames_of(split)
        people = [self.annotations(f) for f in frames]
        if not people:
            pid = ids = fr = np.zeros(0, np.int64)
        else:                               # every frame's people at once, then who is seen
            keep = np.concatenate([a.visible for a in people])
            fr = np.repeat(np.array(frames, dtype=np.int64), [len(a.pids) for a in people])[keep]
            pid = np.concatenate([a.pids for a in people])[keep]
            ids = np.concatenate([a.ids for a in people])[keep]
        xy = self.grid.pid_to_xy(pid).reshape(-1, 2)
        return {"frame": fr, "x": xy[:, 0], "y": xy[:, 1], "id": ids}

    def view_counts(self, split="all", cameras=None) -> np.ndarray:
        """(n,) int: for each row of :meth:`ground_truth` of ``split`` (same order), how many of
        ``cameras`` (0-based indices; default every camera) have a box of that person."""
        cams = list(range(self.n_views)) if cameras is None else list(cameras)
        out = []
        for f in self._frames_of(split):
            a = self.annotations(f)
            keep = a.visible
            out.append((~np.isnan(a.boxes[keep][:, cams, 0])).sum(axis=1).astype(np.int64))
        return np.concatenate(out) if out else np.zeros(0, np.int64)

    # ---- images ----------------------------------------------------------------------
    @cached_property
    def _images(self) -> dict[int, dict[int, Path]]:
        """view -> {image number -> path}, indexed once."""
        out = {}
        for v in range(self.n_views):
            d = self.root / "Image_subsets" / f"C{(self.view_ids[v] if self.view_ids is not None else v) + 1}"
            imgs = {}
            if d.is_dir():
                for p in d.iterdir():
                    if p.suffix.lower() in _IMAGE_EXT and p.stem.isdigit():
                        imgs[int(p.stem)] = p
            out[v] = imgs
        return out

    @property
    def has_images(self) -> bool:
        return any(self._images.values())

    def image_path(self, frame: int, view: int) -> Path | None:
        """Path of a frame's image in a view, or None when absent (PNG or JPG)."""
        return self._images.get(int(view), {}).get(int(frame) + self.image_offset)

    def load_image(self, frame: int, view: int) -> np.ndarray:
        """RGB uint8 (H, W, 3) image; needs OpenCV (the 'images' extra)."""
        p = self.image_path(frame, view)
        if p is None:
            raise DataError(f"no image for frame {frame} in view {view}", self.root / "Image_subsets")
        from mvbench.extras import read_image
        return read_image(p)

    # ---- summary ---------------------------------------------------------------------
    def summary(self) -> dict:
        """Everything `mvbench info` prints, as plain JSON-able data (metres)."""
        counts = np.array([int(self._ann[f].visible.sum()) for f in self.frames]) if self.frames else np.zeros(1)
        x0, x1, y0, y1 = self.grid.extent
        n_out = [len(self.outside(f)) for f in self.outside_frames]
        return {
            "root": str(self.root), "kind": self.kind, "synthetic": bool(self.synthetic),
            "cameras": [{"name": c.name, "resolution": list(c.image_size),
                         "centre_m": [round(float(v), 3) for v in c.center],
                         "height_m": round(float(c.center[2]), 3), "distortion": c.has_distortion,
                         "depth_sign": c.depth_sign} for c in self.cameras],
            "grid": {**self.grid.to_dict(), "extent_m": [x0, x1, y0, y1],
                     "area_m": [round(x1 - x0, 3), round(y1 - y0, 3)]},
            "frames": {"count": len(self.frames), "first": self.frames[0] if self.frames else None,
                       "last": self.frames[-1] if self.frames else None,
                       "train": len(self.split("train")), "test": len(self.split("test")),
                       "test_range": [self.split("test")[0], self.split("test")[-1]] if self.split("test") else None,
                       "frame_rate": self.frame_rate},
            "people": {"total": int(counts.sum()), "per_frame_mean": round(float(counts.mean()), 2),
                       "per_frame_max": int(counts.max())},
            "outside": {"frames": len(n_out), "person_frames": int(sum(n_out)), "of_frames": len(self.frames),
                        "complete": len(n_out) == len(self.frames)} if n_out else None,
            "images": {"present": self.has_images,
                       "per_view": [len(self._images[v]) for v in range(self.n_views)],
                       "frame_offset": self.image_offset},
            "config": self.config.summary() if self.config else None,
        }


def _frame_number(path: Path) -> int | None:
    m = re.match(r"(\d+)", path.stem)
    return int(m.group(1)) if m else None


def load_dataset(root, kind: str | None = None, intrinsics: str | None = None,
                 distortion: bool | None = None, image_offset: int | None = None) -> Dataset:
    """Read a dataset folder in place. ``kind`` (a name of mvbench.datasets.kinds.KINDS:
    'wildtrack', 'wildtrack+', 'multiviewx', 'multiviewx+') is detected from the layout when None.
    ``intrinsics`` picks the calibration folder (default: the kind's, Wildtrack 'intrinsic_zero',
    MultiviewX 'intrinsic'); ``distortion=False`` ignores distortion. ``image_offset``: image
    number = frame + offset (detected when None: MultiviewX's first demo release pairs image N
    with annotation N+1). A ``config.json`` in the folder (GMVD's rig file) gives the grid, camera
    count, image size and frame count, checked against the folder (mvbench.datasets.config)."""
    root = _check_root(Path(root))
    synthetic = _synth_marker(root)
    kind = _resolve_kind(root, kind, synthetic)
    cfg = rig_config.read_config(root, kind)
    if cfg is None and get_kind(kind).needs_config and _marker_grid(root, synthetic) is None:
        raise DataError(f"no config.json: a {get_kind(kind).base} folder's grid, cameras and frames come from its "
                        "config.json", root, hint="write config.json with grid_shape, grid_cell and origin "
                                                  "(docs/datasets.md, \"Your own rig\")")
    grid = _grid_of(root, kind, synthetic, cfg)
    ann_files = sorted((root / ANNOTATIONS_DIR).glob("*.json"), key=lambda p: p.name)   # one folder: by name
    if not ann_files:
        raise DataError("no annotation files (*.json)", root / ANNOTATIONS_DIR)
    if cfg:
        rig_config.check_cameras(cfg, camera_names(root))
    cameras = load_cameras(root, kind, grid, intrinsics, distortion, _image_sizes(root, synthetic, cfg))
    if cfg:
        cfg = rig_config.check_scale(cfg, [c.center for c in cameras])
    files = {}
    for p in ann_files:
        f = _frame_number(p)
        if f is None:
            raise DataError("annotation file name is not a frame number", p)
        if f in files:
            raise DataError(f"two annotation files for frame {f}: {files[f].name} and {p.name}", p.parent)
        files[f] = p
    # with a config.json, a positionID beyond its grid is the config's error (checked below)
    annotations = dict(zip(files, read_frames(list(files.values()), len(cameras), None if cfg else grid.size)))
    if cfg:
        rig_config.check_annotations(cfg, annotations, files)
    ds = Dataset(root, kind, cameras, grid, annotations, _outside_files(root, kind, annotations), 0, synthetic, cfg)
    ds.annotation_files = files
    ds.image_offset = int(_detect_image_offset(ds) if image_offset is None else image_offset)
    return ds


def refuse_partial(root: Path) -> None:
    """A DataError when ``root`` holds the marker an interrupted ``mvbench synth`` leaves."""
    if os.path.lexists(Path(root) / PARTIAL_MARKER):
        raise DataError(f"incomplete: an interrupted mvbench synth left {PARTIAL_MARKER} here; this folder is not "
                        "a complete dataset", root, hint="rerun mvbench synth (with --force) to finish it")


def _check_root(root: Path) -> Path:
    if not root.exists():
        raise DataError("dataset folder not found", root)
    if not root.is_dir():
        raise DataError("not a folder", root)
    refuse_partial(root)
    if not (root / "calibrations").is_dir() or not (root / ANNOTATIONS_DIR).is_dir():
        raise DataError("not a dataset folder: expected calibrations/ and annotations_positions/", root,
                        hint="point at the folder that holds Image_subsets/, annotations_positions/, calibrations/")
    return root


def _synth_marker(root: Path) -> dict | None:
    """mvbench_synth.json of a synthetic set (None for a real one), its fields type-checked."""
    path = root / SYNTH_MARKER
    if not os.path.lexists(path):
        return None
    m = load_json(path)
    if not isinstance(m, dict):
        raise DataError("expected a JSON object", path)
    if m.get("kind") is not None and str(m["kind"]).lower() not in KINDS:
        raise DataError(f"unknown kind {m['kind']!r}", path, hint="one of " + ", ".join(KINDS))
    size = m.get("image_size")
    if size is not None and not (isinstance(size, list) and len(size) == 2
                                 and all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in size)):
        raise DataError("image_size must be [width, height] in pixels", path)
    if m.get("grid") is not None and not isinstance(m["grid"], dict):
        raise DataError("grid must be an object (origin, cell, shape)", path)
    return m


def _resolve_kind(root: Path, kind: str | None, synthetic: dict | None) -> str:
    """The kind asked for (checked against the layout) or the detected one."""
    detected = get_kind(detect_kind(root))
    if synthetic and synthetic.get("kind"):
        written = get_kind(synthetic["kind"])
        detected = written if written.plus or not detected.plus else get_kind(written.base + "+")
    asked = get_kind(kind) if kind else detected
    if asked.base != detected.base:
        raise UsageError(f"folder looks like {detected.name}, not {asked.name}", root)
    return asked.name


def _grid_of(root: Path, kind: str, synthetic: dict | None, cfg=None) -> GroundGrid:
    """The folder's grid: its config.json's, its synth marker's (they must agree), else the kind's."""
    marker = _marker_grid(root, synthetic)
    if cfg is not None:
        if marker is not None and marker.to_dict() | {"name": ""} != cfg.grid.to_dict() | {"name": ""}:
            raise DataError(f"grid {cfg.grid.to_dict()} differs from {SYNTH_MARKER}'s {marker.to_dict()}", cfg.path)
        return cfg.grid
    return marker if marker is not None else get_kind(kind).grid


def _marker_grid(root: Path, synthetic: dict | None) -> GroundGrid | None:
    if synthetic and synthetic.get("grid"):
        try:
            grid = GroundGrid.from_dict(synthetic["grid"])
        except UsageError as e:
            raise DataError(e.detail, root / SYNTH_MARKER) from None
        if not (np.isfinite(grid.cell) and grid.cell > 0 and grid.nx > 0 and grid.ny > 0
                and np.isfinite(grid.origin).all()):
            raise DataError("grid needs a positive cell and shape and a finite origin", root / SYNTH_MARKER)
        return grid
    return None


def _outside_files(root: Path, kind: str, frames) -> dict[int, Path]:
    """frame -> its outside file (:func:`layout.outside_files`) for the annotated ``frames`` (as
    MvCHM's loaders, which look one up per annotation file); a "+" kind needs at least one."""
    found = {f: p for f, p in outside_files(root).items() if f in frames}
    if get_kind(kind).plus and not found:
        raise DataError(f"kind {kind} needs annotations_positions_outside/<frame>_all.json or "
                        "<frame>_outside.json files", root / OUTSIDE_DIR)
    return found


def _image_sizes(root: Path, synthetic: dict | None, cfg=None) -> dict:
    """camera name -> (width, height) from the first image of each view (else config.json's
    img_shape, else the synth record); config.json's img_shape must match the images."""
    names = camera_names(root)
    sizes = {}
    if synthetic and synthetic.get("image_size"):
        sizes = {n: tuple(synthetic["image_size"]) for n in names}
    if cfg is not None and cfg.image_size is not None:
        sizes = {n: cfg.image_size for n in names}
    headers = _header_sizes(root, names)
    if cfg is not None:
        rig_config.check_image_sizes(cfg, headers)
    return sizes | headers


def _header_sizes(root: Path, names: list[str]) -> dict:
    """camera name -> (width, height) from the first image of each view that has one."""
    sizes = {}
    for v, n in enumerate(names):
        d = root / "Image_subsets" / f"C{v + 1}"
        if d.is_dir():
            first = next((p for p in sorted(d.iterdir()) if p.suffix.lower() in _IMAGE_EXT), None)
            s = image_size_of(first) if first else None
            if s:
                sizes[n] = s
    return sizes


def _detect_image_offset(ds: Dataset) -> int:
    imgs = set(ds._images.get(0, {}))
    if imgs:
        fr = set(ds.frames)
        # MultiviewX's first demo release pairs image N with annotation N+1
        if not fr <= imgs and {f - 1 for f in fr} <= imgs:
            return -1
    return 0
