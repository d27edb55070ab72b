"""`mvbench synth OUT --layout gmvd`: a GMVD-like collection of synthetic sequences.

::

    OUT/
      DATASETS/scene<k>/config<c>/seq<s>/   one synthetic set each (mvbench.synth.scene.write_set:
                                            MultiviewX layout, truth/, mvbench_synth.json) + config.json
      train_datapath.csv  test_datapath.csv GMVD's split files; the last scene is held out for test
      mvbench_synth.json                    the collection's marker ("layout": "gmvd", arguments, scenes)

Scene k has its own ground area: a grid of 2.5 cm cells, 12-20 m a side in steps of 0.5 m, from
(0, 0) for scene 1 and from a drawn origin off (0, 0) for the others. It has 1-2 camera
configurations (3-8 cameras on a jittered ellipse around the area, aimed near its centre; the
scenes' first configurations have distinct camera counts, cycling after six scenes) that share
one courtyard, and each configuration 1-2 sequences (different people and sensor noise). At least
one scene has two configurations and one configuration two sequences. Every draw comes from
``seed``: stream [seed, 22] for the camera counts, [seed, 22, k] for scene k's area and
[seed, 22, k, 0] for its number of configurations, [seed, 22, k, c] for configuration c's cameras
and [seed, 22, k, c, 0] for its number of sequences; each sequence is a set of its own seed,
drawn from [seed, 22, k, c, s] (s >= 1). The whole
collection is written like one set (mvbench.synth.output): in a work folder renamed onto OUT when
complete; ``--force`` replaces only an earlier synthetic set. docs/synth.md describes it.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from mvbench._version import __version__
from mvbench.errors import UsageError
from mvbench.grid import GroundGrid
from mvbench.synth.files import MARKER, write_file
from mvbench.synth.output import plan_target, write_whole
from mvbench.synth.people import Tracks, start_regions
from mvbench.synth.rig import CameraSpec, Rig, rig_from_specs
from mvbench.synth.scene import SynthArgs, _integer, check_args, marker_args, simulate, write_set

#: the most scenes of one collection
MAX_SCENES = 20
#: the scenes' cell (metres; GMVD's MultiviewX-like scenes' 2.5 cm)
CELL = 0.025
#: camera counts of a configuration
CAMERAS = (3, 8)
#: the stream of every draw of a collection (after the seed)
STREAM = 22


@dataclass(frozen=True)
class SequencePlan:
    """One sequence to write: its name (``DATASETS/scene1/config1/seq1``), split, checked
    arguments (its rig and its own seed), cameras and people."""

    name: str
    split: str
    args: SynthArgs
    cams: list
    tracks: Tracks | None = None

    @property
    def scene(self) -> str:
        return self.name.rsplit("/", 2)[0]


@dataclass
class CollectionResult:
    """What synth wrote for a collection: the folder, its sequences, counts and seconds."""

    root: Path
    sequences: list[SequencePlan]
    n_images: int = 0
    n_boxes: int = 0
    n_outside_boxes: int = 0
    seconds: dict = field(default_factory=dict)

    def summary_line(self) -> str:
        seqs = self.sequences
        views = sorted({s.args.rig.n_views for s in seqs})
        n_split = {p: sum(1 for s in seqs if s.split == p) for p in ("train", "test")}
        return (f"wrote {self.root}: GMVD-like collection, {len({s.scene for s in seqs})} scenes, "
                f"{len({s.name.rsplit('/', 1)[0] for s in seqs})} configs, {len(seqs)} sequences "
                f"(train {n_split['train']}, test {n_split['test']}), {views[0]}..{views[-1]} cameras, "
                f"{seqs[0].args.frames} frames each, {self.n_images} images, {self.n_boxes} boxes inside the areas, "
                f"{self.n_outside_boxes} outside, in {self.seconds['total']:.1f} s")


def _refuse(rig, density, tracks) -> None:
    """The options that make no sense for a collection, refused by name."""
    if rig is not None:
        raise UsageError(f"--rig {rig} does not apply to --layout gmvd: every scene has its own seeded rigs",
                         hint="leave --rig out, or write one set without --layout gmvd")
    if density is not None:
        raise UsageError(f"--density {density} does not apply to --layout gmvd: a density is one of the "
                         "wildtrack or multiviewx areas, a gmvd scene has its own", hint="leave --density out")
    if tracks is not None:
        raise UsageError("tracks= does not apply to --layout gmvd: every sequence has its own people")


def scene_grid(rng, k: int) -> GroundGrid:
    """Scene ``k``'s ground area: 12-20 m a side (steps of 0.5 m) of 2.5 cm cells; its origin
    (0, 0) for scene 1, else a multiple of 0.5 m in -10..10 that is not (0, 0)."""
    nx, ny = (int(n) * 20 for n in rng.integers(24, 41, 2))
    origin = (0.0, 0.0)
    if k > 1:
        while origin == (0.0, 0.0):
            origin = tuple(float(v) * 0.5 for v in rng.integers(-20, 21, 2))
    return GroundGrid(origin, CELL, (nx, ny), f"mvbench-gmvd-scene{k}")


def config_specs(rng, grid: GroundGrid, n: int) -> tuple[CameraSpec, ...]:
    """``n`` cameras (Camera1..n) on a jittered ellipse 2-5 m beyond the area's edges, 2.5-5 m
    high, each aimed at a point near the area's centre, f 900-1300 px at 1920 x 1080."""
    x0, x1, y0, y1 = grid.extent
    cx, cy, a, b = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
    phase = rng.uniform(0, 2 * math.pi)
    specs = []
    for i in range(n):
        ang = phase + 2 * math.pi * (i + rng.uniform(-0.25, 0.25)) / n
        d = rng.uniform(2.0, 5.0)
        x, y, z = cx + (a + d) * math.cos(ang), cy + (b + d) * math.sin(ang), rng.uniform(2.5, 5.0)
        tx, ty = cx + rng.uniform(-0.2, 0.2) * a, cy + rng.uniform(-0.2, 0.2) * b
        yaw = math.degrees(math.atan2(ty - y, tx - x))
        pitch = math.degrees(math.atan2(z, 0.75 * math.hypot(tx - x, ty - y)))
        specs.append(CameraSpec(f"Camera{i + 1}", (round(x, 4), round(y, 4), round(z, 4)), round(yaw, 4),
                                round(pitch, 4), round(rng.uniform(-1.5, 1.5), 4), round(rng.uniform(900, 1300), 1)))
    return tuple(specs)


def _shape(seed: int, scenes: int) -> list[list[int]]:
    """Per scene, the number of sequences of each of its 1-2 configurations (1-2 each), drawn;
    then scene 1 gets a second configuration if no scene has one, and its first configuration a
    second sequence if none has."""
    shape = []
    for k in range(1, scenes + 1):
        n_cfg = int(np.random.default_rng([seed, STREAM, k, 0]).integers(1, 3))
        shape.append([int(np.random.default_rng([seed, STREAM, k, c, 0]).integers(1, 3)) for c in range(1, n_cfg + 1)])
    if all(len(cfgs) == 1 for cfgs in shape):
        shape[0].append(1)
    if all(n == 1 for cfgs in shape for n in cfgs):
        shape[0][0] = 2
    return shape


def scene_rigs(seed: int, scenes: int) -> list[list[tuple[Rig, int]]]:
    """Per scene, per configuration: (its rig, its number of sequences). The configurations of a
    scene share its grid and its courtyard (walls around all their cameras)."""
    rng = np.random.default_rng([seed, STREAM])
    lo, hi = CAMERAS
    counts = np.concatenate([rng.permutation(hi - lo + 1) + lo for _ in range(-(-scenes // (hi - lo + 1)))])
    out = []
    for k, n_seqs in enumerate(_shape(seed, scenes), 1):
        r = np.random.default_rng([seed, STREAM, k])
        grid = scene_grid(r, k)
        style, salt = ("slabs", "cobbles")[int(r.integers(0, 2))], int(r.integers(0, 997))
        specs = []
        for c in range(1, len(n_seqs) + 1):
            rc = np.random.default_rng([seed, STREAM, k, c])
            specs.append(config_specs(rc, grid, int(counts[k - 1]) if c == 1 else int(rc.integers(lo, hi + 1))))
        every = tuple(sp for cfg in specs for sp in cfg)
        out.append([(rig_from_specs(f"gmvd:scene{k}/config{c}", grid, cfg, every, style, salt), n)
                    for c, (cfg, n) in enumerate(zip(specs, n_seqs), 1)])
    return out


def sequence_seed(seed: int, k: int, c: int, s: int) -> int:
    """The seed (0 .. 2**63 - 1) of sequence s of configuration c of scene k."""
    return int(np.random.SeedSequence([seed, STREAM, k, c, s]).generate_state(1, np.uint64)[0]) >> 1


def plan(scenes: int, frames, people, outside, scale, seed: int, image_format, boxes, min_visible) -> list[SequencePlan]:
    """Every sequence with its arguments checked (its rig, its own seed), people not yet drawn."""
    out = []
    for k, configs in enumerate(scene_rigs(seed, scenes), 1):
        for c, (rig, n_seq) in enumerate(configs, 1):
            for s in range(1, n_seq + 1):
                a = check_args(rig, frames, people, outside, scale, sequence_seed(seed, k, c, s), image_format,
                               boxes, min_visible)
                out.append(SequencePlan(f"DATASETS/scene{k}/config{c}/seq{s}", "test" if k == scenes else "train",
                                        a, rig.cameras(a.scale)))
    return out


def simulate_all(plans: list[SequencePlan]) -> list[SequencePlan]:
    """Every sequence's people, drawn before anything is written. A crowd that does not fit a
    scene is refused with the most that fit every configuration of the collection."""
    try:
        return [replace(p, tracks=simulate(p.args, p.cams)) for p in plans]
    except UsageError:
        a = plans[0].args
        for option, n, which in (("--people", a.people, 0), ("--outside", a.outside, 1)):
            caps = {p.name.rsplit("/", 1)[0]: start_regions(p.args.rig, p.cams, a.people, np.random.default_rng(0))[which]
                    .capacity() for p in plans}
            where, cap = min(caps.items(), key=lambda kv: kv[1])
            if n > cap:
                raise UsageError(f"{option} {n}: at most {cap} people fit {'inside' if which == 0 else 'around'} the "
                                 f"area of every configuration ({where} holds the fewest)",
                                 hint=f"use {option} {cap} or fewer") from None
        raise


def config_json(p: SequencePlan) -> dict:
    """The sequence's config.json, as GMVD writes one for a MultiviewX-like scene (metres;
    grid_shape [R, C] = [cells along y, cells along x], region_size in the same order)."""
    g, (w, h) = p.args.rig.grid, p.cams[0].image_size
    return {"Dataset": f"mvbench synth {p.name.split('/', 1)[1]}", "num_cam": len(p.cams),
            "num_frames": p.args.rig.frame_numbers(p.args.frames)[-1] + 1, "img_shape": [h, w],
            "grid_shape": [g.ny, g.nx], "grid_cell": g.cell, "origin": [g.origin[0], g.origin[1]],
            "region_size": [round(g.ny * g.cell, 6), round(g.nx * g.cell, 6)]}


def split_file(plans: list[SequencePlan], split: str) -> bytes:
    """GMVD's split file of ``split``: ``split,./GMVD_DATA/<name>,train_ratio,sample_require`` per
    sequence, train_ratio 1 (train) or 0 (test), sample_require = num_frames (every frame)."""
    ratio = 1 if split == "train" else 0
    return "".join(f"{split},./GMVD_DATA/{p.name},{ratio},{config_json(p)['num_frames']}\n"
                   for p in plans if p.split == split).encode()


def collection_marker(plans: list[SequencePlan], args: dict) -> dict:
    """mvbench_synth.json of the collection: its layout, arguments and scenes (no timestamps)."""
    scenes: dict[str, dict] = {}
    for p in plans:
        sc = scenes.setdefault(p.scene, {"name": p.scene, "grid": p.args.rig.grid.to_dict(), "split": p.split,
                                         "sequences": []})
        sc["sequences"].append({"name": p.name, "cameras": len(p.cams), "seed": p.args.seed})
    return {"layout": "gmvd", "args": args, "seed": args["seed"], "mvbench_version": __version__,
            "test_scene": plans[-1].scene, "split_files": ["train_datapath.csv", "test_datapath.csv"],
            "scenes": list(scenes.values())}


def _dump(obj, indent: int) -> bytes:
    return (json.dumps(obj, indent=indent, sort_keys=False) + "\n").encode()


def write_collection(work: Path, plans: list[SequencePlan], args: dict, result: CollectionResult,
                     progress=None) -> None:
    """Every sequence folder with its config.json, the split files and the marker, into ``work``."""
    total, done = sum(len(p.cams) for p in plans), 0
    for p in plans:
        def each(v, _n, name, base=done, p=p):
            if progress:
                progress(base + v, total, f"{p.name} {name}")
        r = write_set(work / p.name, p.args, p.cams, p.tracks, dict(marker_args(p.args), collection=p.name), each)
        done += len(p.cams)
        write_file(work / p.name / "config.json", _dump(config_json(p), 4))
        result.n_images += len(p.cams) * p.args.frames
        result.n_boxes += r["n_boxes"]
        result.n_outside_boxes += r["n_outside_boxes"]
        for key, sec in r["seconds"].items():
            result.seconds[key] = result.seconds.get(key, 0.0) + sec
    for split in ("train", "test"):
        write_file(work / f"{split}_datapath.csv", split_file(plans, split))
    write_file(work / MARKER, _dump(collection_marker(plans, args), 2))


def synth_collection(out, scenes=None, frames=40, people=20, outside=10, scale=0.25, seed=0, image_format=None,
                     boxes="full", min_visible=1, force=False, progress=None, rig=None, density=None,
                     tracks=None) -> CollectionResult:
    """Write a GMVD-like collection of ``scenes`` (None: 3; 2..MAX_SCENES) scenes to ``out`` (see
    the module docstring); ``frames``, ``people``, ``outside``, ``scale``, ``image_format``,
    ``boxes`` and ``min_visible`` are every sequence's, as for one set. ``rig``, ``density`` and
    ``tracks`` are refused (they make no sense for a collection)."""
    t_start = time.perf_counter()
    _refuse(rig, density, tracks)
    scenes = _integer("--scenes", 3 if scenes is None else scenes, 2, MAX_SCENES)
    seed = _integer("--seed", seed, 0, 2 ** 63 - 1)
    plans = plan(scenes, frames, people, outside, scale, seed, image_format, boxes, min_visible)
    try:
        target = plan_target(out, bool(force))
    except OSError as e:
        raise UsageError(f"cannot use this folder: {e.strerror or e}", e.filename or out) from None
    plans = simulate_all(plans)
    a = plans[0].args
    args = {"layout": "gmvd", "scenes": scenes, "frames": a.frames, "people": a.people, "outside": a.outside,
            "scale": a.scale, "seed": seed, "image_format": a.image_format, "boxes": a.boxes,
            "min_visible": a.min_visible}
    result = CollectionResult(Path(out), plans, seconds={"simulate": time.perf_counter() - t_start})
    write_whole(target, out, lambda work: write_collection(work, plans, args, result, progress))
    result.seconds["total"] = time.perf_counter() - t_start
    return result
