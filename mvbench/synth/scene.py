"""`mvbench synth`: a seeded, rendered multiview pedestrian scene in the real datasets' on-disk layout.

Pieces, each usable on its own: :func:`make_rig` (:mod:`mvbench.synth.rig`: cameras that resemble
Wildtrack's, MultiviewX's or a ring), :func:`simulate_people` (:mod:`mvbench.synth.people`: smooth
walking/standing trajectories with stable ids, inside and outside the detection area, where
:mod:`mvbench.synth.density` says people walk),
:mod:`mvbench.synth.render` (ray-cast images, z-buffered), :mod:`mvbench.synth.files` (calibrations,
annotations, truth, marker), :mod:`mvbench.synth.output` (the folder appears whole or not at all),
and :func:`synth`, which validates its arguments and runs them in order (:func:`write_set` writes
one set; :mod:`mvbench.synth.collection` a GMVD-like collection of them, ``layout='gmvd'``).
Units: metres, radians inside; pixels of the written (scaled) images. docs/synth.md describes the files.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mvbench.errors import UsageError
from mvbench.extras import require
from mvbench.synth.files import (MARKER, TRUTH_README, Rendered, encode_ids, encode_rgb,  # noqa: F401 (re-exported)
                                 read_id_mask, read_truth_frame, write_calibrations, write_file, write_frames,
                                 write_marker, write_truth_tables)
from mvbench.synth.output import OUTPUTS, PARTIAL, abort, commit, plan_target, start, write_whole  # noqa: F401
from mvbench.synth.density import Density, resolve_density
from mvbench.synth.people import Tracks, check_crowd, simulate_people  # noqa: F401
from mvbench.synth.rig import FRAME_DT, RIGS, RING_GRID, CameraSpec, Rig, image_size_for, make_rig  # noqa: F401

#: the most person-views (frames x cameras x people) one set may hold: its per-view records take
#: about 80 bytes each in memory (10 million: 0.8 GB)
MAX_PERSON_VIEWS = 10_000_000
MAX_SEED = 2 ** 63 - 1


@dataclass
class SynthResult:
    """What synth wrote: the folder, the rig, frame numbers, and counts."""

    root: Path
    rig: Rig
    frames: list[int]
    n_images: int
    n_boxes: int
    n_outside_boxes: int
    seconds: dict = field(default_factory=dict)

    def summary_line(self) -> str:
        """What `mvbench synth` prints when done."""
        return (f"wrote {self.root}: {self.rig.name} rig ({self.rig.kind} layout), {self.rig.n_views} views, "
                f"{len(self.frames)} frames ({self.frames[0]}..{self.frames[-1]}), {self.n_images} images, "
                f"{self.n_boxes} boxes inside the area, {self.n_outside_boxes} outside, in {self.seconds['total']:.1f} s")


def _integer(option: str, v, lo: int, hi: int | None = None) -> int:
    """An integer argument (int, integral float or its decimal string) in [lo, hi], else UsageError."""
    try:
        if isinstance(v, bool):
            raise TypeError
        iv = int(v.strip()) if isinstance(v, str) else int(v)
        if iv != v and not isinstance(v, str):
            raise ValueError
    except (TypeError, ValueError, OverflowError):
        raise UsageError(f"{option} must be an integer, got {v!r}") from None
    if iv < lo or (hi is not None and iv > hi):
        raise UsageError(f"{option} must be an integer {f'>= {lo}' if hi is None else f'in {lo}..{hi}'}, got {iv}")
    return iv


@dataclass(frozen=True)
class SynthArgs:
    """synth's arguments, checked: the rig, counts, image scale and format, box mode, seed, density."""

    rig: Rig
    frames: int
    people: int
    outside: int
    scale: float
    seed: int
    image_format: str
    boxes: str
    min_visible: int
    #: where people walk (None: uniformly, the walk model of sets written before --density)
    density: Density | None = None
    #: ``--cameras``: the whole rig's 0-based indices of the views written (None: every camera)
    view_ids: tuple[int, ...] | None = None


def check_args(rig, frames, people, outside, scale, seed, image_format, boxes, min_visible,
               tracks: Tracks | None = None, density=None) -> SynthArgs:
    """Validate every argument of synth (the same UsageErrors for Python callers and the CLI).
    ``rig``: a name (None: wildtrack) or a :class:`Rig` of the caller's."""
    seed = _integer("--seed", seed, 0, MAX_SEED)
    if isinstance(rig, Rig):        # Python only: a rig built by the caller (mvbench.synth.collection)
        R = rig
    elif rig is None or isinstance(rig, str):
        R = make_rig("wildtrack" if rig is None else rig, salt=seed % 997)
    else:
        raise UsageError(f"--rig must be a name, got {rig!r}", hint="use wildtrack, multiviewx or ring:N")
    dens = resolve_density(density, R)
    dens = dens.within(R.grid.extent) if dens is not None else None
    if tracks is not None:
        if not isinstance(tracks, Tracks):
            raise UsageError(f"tracks must be a mvbench.synth.people.Tracks, got {type(tracks).__name__}")
        frames, people = tracks.n_frames, int((~tracks.starts_outside).sum())
        outside = int(tracks.starts_outside.sum())
    frames = _integer("--frames", frames, 1, R.max_frames)
    people = _integer("--people", people, 0)
    outside = _integer("--outside", outside, 0)
    min_visible = _integer("--min-visible", min_visible, 1)
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise UsageError(f"--scale must be a number, got {scale!r}") from None
    if not (math.isfinite(scale) and 0.02 <= scale <= 2.0):
        raise UsageError(f"--scale must be in [0.02, 2], got {scale}")
    if boxes not in ("full", "visible"):
        raise UsageError(f"--boxes must be full or visible, got {boxes!r}")
    fmt = str(image_format or R.image_format).lower().lstrip(".")
    fmt = "jpg" if fmt == "jpeg" else fmt
    if fmt not in ("png", "jpg"):
        raise UsageError(f"--image-format must be png or jpg, got {image_format!r}")
    work = frames * R.n_views * (people + outside)
    if work > MAX_PERSON_VIEWS:
        check_crowd(R, people, outside)   # when the crowd cannot be placed, say that first
        raise UsageError(f"--frames {frames} x {R.n_views} views x {people + outside} people = {work:,} person-views; "
                         f"at most {MAX_PERSON_VIEWS:,} fit in one set", hint="write fewer frames or several sets")
    return SynthArgs(R, frames, people, outside, scale, seed, fmt, boxes, min_visible, dens)


def render_images(root: Path, a: SynthArgs, cams, tracks: Tracks, fnums, progress=None) -> tuple[Rendered, dict]:
    """Render and write every image and truth id mask; returns the per-view counts and boxes and
    the seconds spent on backdrops and rendering. Encoding and writing run in threads (OpenCV
    releases the GIL) while the next frame renders."""
    from concurrent.futures import ThreadPoolExecutor
    from mvbench.synth.render import finish_image, render_backdrop, render_view

    rnd = Rendered.empty(len(fnums), len(cams), tracks.n_people)
    ext = "." + a.image_format
    t_render = t_bg = 0.0
    for v in range(len(cams)):   # the folders exist before the writer threads start
        for sub in (Path("Image_subsets"), Path("truth") / "masks"):
            (root / sub / f"C{v + 1}").mkdir(parents=True, exist_ok=True)
    pool = ThreadPoolExecutor(max_workers=max(1, min(2, (os.cpu_count() or 2) - 1)))

    def save(path, img, is_ids):
        write_file(path, encode_ids(img) if is_ids else encode_rgb(img, ext))

    try:
        for v, cam in enumerate(cams):
            t0 = time.perf_counter()
            backdrop = render_backdrop(cam, a.rig.env, supersample=2)
            t_bg += time.perf_counter() - t0
            gain_rng = np.random.default_rng([a.seed, 5, a.view_ids[v] if a.view_ids else v])
            gain = tuple(float(g) for g in 1.0 + gain_rng.normal(0, 0.012, 3) + gain_rng.normal(0, 0.04))
            jobs = []
            for i, f in enumerate(fnums):
                t0 = time.perf_counter()
                vr = render_view(cam, tracks.bodies(i), backdrop)
                rnd.n_in[i, v], rnd.n_vis[i, v], rnd.cut[i, v] = vr.n_in_image, vr.n_visible, vr.cut
                rnd.box_full[i, v], rnd.box_vis[i, v] = vr.box_full, vr.box_visible
                img = finish_image(vr.rgb, np.random.default_rng([a.seed, 6, a.view_ids[v] if a.view_ids else v, f]),
                                   gain=gain)
                t_render += time.perf_counter() - t0
                stem = a.rig.image_stem(f)
                jobs.append(pool.submit(save, root / "Image_subsets" / f"C{v + 1}" / (stem + ext), img, False))
                jobs.append(pool.submit(save, root / "truth" / "masks" / f"C{v + 1}" / (stem + ".png"), vr.ids, True))
                if len(jobs) > 16:  # bound the images waiting in memory
                    jobs.pop(0).result()
            for j in jobs:
                j.result()
            if progress:
                progress(v + 1, len(cams), cam.name)
    finally:
        pool.shutdown(wait=True)
    return rnd, {"backdrop": t_bg, "render": t_render}


def simulate(a: SynthArgs, cams) -> Tracks:
    """The people of a set, drawn from its seed (stream 4)."""
    rng_people = np.random.default_rng(np.random.SeedSequence([a.seed, 4]).spawn(1)[0])
    return simulate_people(a.rig, a.frames, a.people, a.outside, rng_people, cameras=cams, density=a.density)


def marker_args(a: SynthArgs, custom: bool = False) -> dict:
    """The ``args`` that mvbench_synth.json records for a set written with ``a``."""
    return {"rig": a.rig.name, "frames": a.frames, "people": a.people, "outside": a.outside, "scale": a.scale,
            "seed": a.seed, "image_format": a.image_format, "boxes": a.boxes, "min_visible": a.min_visible,
            **({"density": a.density.name} if a.density is not None and not custom else {}),
            **({"density_uses_test_labels": True} if a.density is not None and a.density.uses_test_labels
               and not custom else {}),
            **({"custom_tracks": True} if custom else {})}


def write_set(root: Path, a: SynthArgs, cams, tracks: Tracks, args: dict, progress=None) -> dict:
    """Write one whole set into the folder ``root``: calibrations, images and id masks, annotations,
    truth and the marker recording ``args``. Returns its box counts and the seconds spent."""
    R = a.rig
    fnums = R.frame_numbers(a.frames)
    write_calibrations(root, R, cams)
    rnd, seconds = render_images(root, a, cams, tracks, fnums, progress)
    t0 = time.perf_counter()
    n_boxes, n_out_boxes, track_rows = write_frames(root, R, cams, fnums, tracks, rnd, a.boxes, a.min_visible,
                                                    a.outside > 0, "." + a.image_format)
    write_truth_tables(root, tracks, track_rows)
    write_marker(root, R, fnums, cams[0].image_size, args, a.seed, a.boxes)
    seconds["annotations"] = time.perf_counter() - t0
    return {"frames": fnums, "n_boxes": n_boxes, "n_outside_boxes": n_out_boxes, "seconds": seconds}


def synth(out, rig: str | None = None, frames: int = 40, people: int = 20, outside: int = 10,
          scale: float = 0.25, seed: int = 0, image_format: str | None = None, boxes: str = "full",
          min_visible: int = 1, density: str | None = None, layout: str = "dataset", scenes: int | None = None,
          force: bool = False, progress=None, tracks: Tracks | None = None, cameras=None):
    """Write a synthetic dataset to ``out`` (see the module docstring and docs/synth.md).

    ``rig``: 'wildtrack' (None), 'multiviewx' or 'ring:N'.
    ``boxes``: 'full' writes each annotated box as the person's whole silhouette inside the image
    (the real datasets' convention: occluders do not shrink a box); 'visible' writes the extent of
    the unoccluded pixels only. A view gets a box when at least ``min_visible`` of the person's
    pixels are unoccluded. ``image_format`` None: the real dataset's (Wildtrack png, else jpg).
    ``seed``: 0 .. 2**63 - 1. ``progress(done, total, what)`` is called as views are rendered.
    ``tracks`` (Python only): people to render instead of simulated ones (``frames``, ``people``
    and ``outside`` are then taken from it; positions should lie on the grid's 2.5 cm lattice).
    ``density``: where people walk: 'uniform', 'wildtrack', 'multiviewx' (the shipped train
    densities, annotations/<name>.density.json) or a .density.json file; None: the rig's own
    (wildtrack and multiviewx rigs: their dataset's; ring:N: uniform). 'uniform' writes the sets
    of mvbench before --density byte for byte.
    ``layout``: 'dataset' (one dataset folder in the rig's layout) or 'gmvd' (a GMVD-like
    collection of ``scenes`` scenes, each with its own rigs: :mod:`mvbench.synth.collection`,
    which returns its own result; ``rig``, ``density`` and ``tracks`` do not apply to it).
    The set appears in ``out`` only when complete (mvbench.synth.output); missing parent folders
    of ``out`` are created. ``cameras`` ('1,3,5,7' or names of the rig): only those views of the
    same scene and people are rendered and written, renumbered 1..k in the rig's order (their
    names kept); the marker's ``args.cameras`` records which cameras of the rig they are.
    """
    t_start = time.perf_counter()
    require("mvbench synth", "cv2")
    if cameras is not None and layout == "gmvd":
        raise UsageError("--cameras applies to one rig (--layout dataset): a collection's rigs are its own",
                         hint="leave --cameras out with --layout gmvd")
    if layout == "gmvd":
        from mvbench.synth.collection import synth_collection
        return synth_collection(out, scenes, frames, people, outside, scale, seed, image_format, boxes, min_visible,
                                force, progress, rig=rig, density=density, tracks=tracks)
    if layout != "dataset":
        raise UsageError(f"--layout must be dataset or gmvd, got {layout!r}")
    if scenes is not None:
        raise UsageError("--scenes applies only to --layout gmvd (a collection of scenes)",
                         hint="add --layout gmvd, or leave --scenes out")
    a = check_args(rig, frames, people, outside, scale, seed, image_format, boxes, min_visible, tracks, density)
    try:
        target = plan_target(out, bool(force))
    except OSError as e:
        raise UsageError(f"cannot use this folder: {e.strerror or e}", e.filename or out) from None
    cams = a.rig.cameras(a.scale)
    sub = _camera_subset(a, cams, cameras)
    custom = tracks is not None
    if not custom and a.density is not None and a.density.uses_test_labels:
        print(f"mvbench: warning: --density {density}: made from a TEST split's labels (use_test_labels in its "
              "file, recorded in this set's marker); a set made with it must not train or tune a method that is "
              "scored on that test split", file=sys.stderr)
    if not custom:
        tracks = simulate(a, cams)        # the whole rig's scene: a subset sees the same people
    seconds = {"simulate": time.perf_counter() - t_start}
    done = {}
    args = marker_args(a, custom)
    if sub is not None:
        a, cams, args["cameras"] = sub
    write_whole(target, out, lambda work: done.update(write_set(work, a, cams, tracks, args, progress)))
    seconds.update(done["seconds"])
    seconds["total"] = time.perf_counter() - t_start
    return SynthResult(Path(out), a.rig, done["frames"], len(cams) * a.frames, done["n_boxes"],
                       done["n_outside_boxes"], seconds)


def _camera_subset(a: SynthArgs, cams, cameras):
    """(args on the rig of those cameras, their cameras, the marker's record) for ``cameras``
    (None: None); views in the rig's order, so that the folder's camera order is theirs."""
    if cameras is None:
        return None
    from dataclasses import replace

    from mvbench.datasets.cameras import parse_camera_list
    names = [s.name for s in a.rig.specs]
    idx = tuple(sorted(parse_camera_list(cameras, names)))
    rig = replace(a.rig, specs=tuple(a.rig.specs[i] for i in idx))
    record = {"numbers": [i + 1 for i in idx], "names": [names[i] for i in idx], "of": len(names), "rig": names}
    return replace(a, rig=rig, view_ids=idx), [cams[i] for i in idx], record
