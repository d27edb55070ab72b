"""What is on disk: dataset kind detection, camera loading, folder resolution, standard splits."""
from __future__ import annotations

import os
import re
import struct
from pathlib import Path

import numpy as np

from mvbench.calibration import read_extrinsics, read_intrinsics
from mvbench.errors import CalibrationError, DataError, UsageError
from mvbench.fileio import check_readable
from mvbench.geometry import Camera, detect_depth_sign, rodrigues
from mvbench.grid import GroundGrid
from mvbench.datasets.kinds import (KINDS, OUTSIDE_DIR, base_kinds, get_kind,  # noqa: F401  (KINDS re-exported)
                                    outside_suffix_of)

SYNTH_MARKER = "mvbench_synth.json"
#: left by an interrupted ``mvbench synth``: a folder holding it is not a complete dataset
PARTIAL_MARKER = ".mvbench_synth.partial"


def standard_split(kind: str, frames=None, split: str = "test") -> list[int]:
    """Frames of a split as the field defines it: the first 90 % train, the last 10 % test.

    Wildtrack (0..1995 step 5): test = 1800..1995; MultiviewX (0..399): test = 360..399; the
    synthetic sets follow the same rule. ``frames=None`` uses the real dataset's frame list.
    """
    k = get_kind(kind)
    if frames is None:
        frames = k.canonical_frames
    frames = sorted(int(f) for f in frames)
    n_train = int(k.train_fraction * len(frames))
    if split == "train":
        return frames[:n_train]
    if split == "test":
        return frames[n_train:]
    if split in ("all", None):
        return frames
    raise UsageError(f"unknown split {split!r}", hint="use train, test or all")


#: The share of the train split held out for validation (the baseline's convention: its last 10 %).
VAL_FRACTION = 0.1


def split_train_val(frames, val_fraction: float = VAL_FRACTION) -> tuple[list[int], list[int]]:
    """The train split's first (1 - f) frames to fit, its last f to validate (contiguous)."""
    frames = sorted(frames)
    n_val = int(round(val_fraction * len(frames)))
    if n_val < 1 or n_val >= len(frames):
        raise UsageError(f"cannot hold out {val_fraction:.0%} of {len(frames)} train frames for validation")
    return frames[:-n_val], frames[-n_val:]


def find_dataset_root(name: str, root=None) -> Path:
    """Resolve ``--dataset NAME``: ``root`` if given, else $MVBENCH_DATA/<name>, else ./data/<name>.

    Accepts the usual folder names (Wildtrack, Wildtrack_dataset, MultiviewX, ...).
    """
    if root is not None:
        p = Path(root)
        if not p.is_dir():
            raise DataError("dataset folder not found", p)
        return p
    known = KINDS.get(name.lower())
    names = [name] + list(known.folder_names if known else ()) + ([name.rstrip("+") + "_plus"] if name.endswith("+") else [])
    names = list(dict.fromkeys(names))                  # each folder named once in the message
    from mvbench.datasets.datapaths import DATA_ENV, data_dir
    bases = [data_dir()] if data_dir() is not None else []
    bases.append(Path("data"))
    tried = list(dict.fromkeys(str(b / n) for b in bases for n in names))
    for p in map(Path, tried):
        if p.is_dir():
            return p
    raise DataError(f"no folder for dataset {name!r}; looked in {', '.join(tried)}",
                    hint=f"pass --root PATH or set {DATA_ENV}")


def detect_kind(root: Path) -> str:
    """'wildtrack', 'multiviewx' (+ when outside annotations exist) from the folder's layout."""
    ext = root / "calibrations" / "extrinsic"
    names = sorted(p.stem[5:] for p in ext.glob("extr_*.xml"))
    if not names:
        raise DataError("no calibrations/extrinsic/extr_*.xml files: not a Wildtrack/MultiviewX layout", root)
    base = next((k.name for k in base_kinds() if all(re.match(k.camera_pattern, n) for n in names)), None)
    if base is None:
        raise DataError(f"camera names {names} are neither Wildtrack's (CVLab*, IDIAP*) nor MultiviewX's "
                        "(Camera*)", ext, hint="pass kind= explicitly")
    return base + ("+" if outside_files(root) else "")


def outside_files(root: Path) -> dict[int, Path]:
    """frame -> its file in annotations_positions_outside/: ``<frame>_all.json`` (cm) or
    ``<frame>_outside.json`` (m), the frame being the name's leading digits; other files (the
    annotator's report) are not outside files. Two files for one frame are a DataError: which
    one the field's loader would read depends on the dataset, so mvbench does not guess."""
    found: dict[int, Path] = {}
    out_dir = root / OUTSIDE_DIR
    if not out_dir.is_dir():
        return found
    for p in sorted(out_dir.glob("*.json")):
        m = re.match(r"(\d+)", p.name)
        if not m or outside_suffix_of(p.name) is None:
            continue
        f = int(m.group(1))
        if f in found:
            raise DataError(f"two outside files for frame {f}: {found[f].name} and {p.name}", out_dir,
                            hint="keep one (Wildtrack+ reads <frame>_all.json, MultiviewX+ <frame>_outside.json)")
        found[f] = p
    return found


def camera_names(root: Path) -> list[str]:
    """Camera names in view order (viewNum 0..V-1): Wildtrack CVLab1-4, IDIAP1-3; Camera1..N."""
    names = [p.stem[5:] for p in (root / "calibrations" / "extrinsic").glob("extr_*.xml")]

    def key(n):
        m = re.match(r"([A-Za-z]+)(\d+)$", n)
        return (m.group(1), int(m.group(2))) if m else (n, 0)
    return sorted(names, key=key)


def image_size_of(path: Path) -> tuple[int, int] | None:
    """(width, height) from a PNG or JPEG header, without decoding the image (None when the
    header says neither); a FIFO, device or dangling link is a DataError naming it."""
    try:
        check_readable(path, "image")
    except UsageError as e:
        raise DataError(e.detail, path) from None
    try:
        with open(path, "rb") as f:
            head = f.read(32)
            if head[:8] == b"\x89PNG\r\n\x1a\n":
                w, h = struct.unpack(">II", head[16:24])
                return int(w), int(h)
            if head[:2] != b"\xff\xd8":
                return None
            f.seek(2)
            while True:
                marker = f.read(2)
                if len(marker) < 2 or marker[0] != 0xFF:
                    return None
                if marker[1] in (0xD8, 0x01) or 0xD0 <= marker[1] <= 0xD7:
                    continue
                seglen = struct.unpack(">H", f.read(2))[0]
                if marker[1] in (0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF):
                    h, w = struct.unpack(">xHH", f.read(5))
                    return int(w), int(h)
                f.seek(seglen - 2, 1)
    except (OSError, struct.error):
        return None


def load_cameras(root: Path, kind: str, grid: GroundGrid, intrinsics: str | None = None,
                 distortion: bool | None = None, image_sizes: dict | None = None) -> list[Camera]:
    """Cameras of a dataset folder, t in metres, depth sign detected per camera.

    ``intrinsics``: folder under calibrations/ ('intrinsic_zero', 'intrinsic_original',
    'intrinsic'); default as the field does. ``distortion=False`` zeroes the coefficients.
    """
    k = get_kind(kind)
    cal = root / "calibrations"
    folder = intrinsics or k.default_intrinsics
    if folder in ("zero", "original"):
        folder = "intrinsic_" + folder
    if not (cal / folder).is_dir():
        have = sorted(p.name for p in cal.iterdir() if p.is_dir() and p.name.startswith("intrinsic"))
        raise CalibrationError(f"no intrinsics folder {folder!r} (have: {', '.join(have) or 'none'})", cal)
    cams = []
    for name in camera_names(root):
        ipath = cal / folder / f"intr_{name}.xml"
        if not os.path.lexists(ipath):
            raise CalibrationError(f"missing intrinsic file for camera {name}", ipath)
        K, dist = read_intrinsics(ipath)
        rvec, tvec = read_extrinsics(cal / "extrinsic" / f"extr_{name}.xml", k.tvec_unit)
        if distortion is False:
            dist = np.zeros_like(dist)
        size = (image_sizes or {}).get(name, (1920, 1080))
        R = rodrigues(rvec)
        sign = detect_depth_sign(K, R, tvec, size, grid)
        cams.append(Camera(K=K, R=R, t=tvec, dist=dist, image_size=size, name=name, depth_sign=sign))
    return cams


def load_cameras_from(calib_root, ds, intrinsics: str | None = None, distortion: bool | None = None) -> list[Camera]:
    """Cameras read from another folder's calibrations/ (same camera names as ``ds``), keeping
    ``ds``'s image sizes: to test one release's calibrations against another's annotations."""
    from mvbench.datasets.dataset import refuse_partial
    calib_root = Path(calib_root)
    if (calib_root / "extrinsic").is_dir() and not (calib_root / "calibrations").is_dir():
        calib_root = calib_root.parent
    refuse_partial(calib_root)
    if not (calib_root / "calibrations").is_dir():
        raise CalibrationError("no calibrations/ folder", calib_root, hint="--calib-from takes a dataset folder or its calibrations/")
    names = camera_names(calib_root)
    have = [c.name for c in ds.cameras]
    if names != have:
        raise CalibrationError(f"cameras {names} differ from the dataset's {have}", calib_root / "calibrations")
    sizes = {c.name: c.image_size for c in ds.cameras}
    return load_cameras(calib_root, ds.kind, ds.grid, intrinsics, distortion, sizes)
