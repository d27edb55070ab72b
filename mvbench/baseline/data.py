"""What a baseline run trains on: one dataset folder, or the train sequences of a GMVD collection.

A run holds one :class:`Part` per folder (a sequence of a collection, or the one dataset folder),
each with its own Dataset — grid, cameras, image size — and its fit and validation frames. The
BEV network is fully convolutional, so parts of different grids and rigs train one model: each
batch comes from one part, on that part's pillar grid.

Frames. One folder: the train split minus its last ``val_fraction`` (contiguous), as always. A
collection: each sequence's train frames by its split files (:meth:`Collection.split_frames`),
the last ``val_fraction`` of each sequence's held out for validation (at least one frame where the
sequence has two or more; a sequence with one train frame only trains). ``max_frames`` keeps that
many evenly spaced fit frames over all parts (and ``max(2, max_frames // 4)`` validation frames).

Validation scores every part together: a frame of part ``i`` is keyed ``i * KEY_STRIDE + frame``
(part 0 keeps its frame numbers), so one strict evaluation gives the pooled MODA.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mvbench.datasets.layout import split_train_val
from mvbench.errors import UsageError

#: validation frame keys: part i's frame f is i * KEY_STRIDE + f
KEY_STRIDE = 10 ** 9


@dataclass
class Part:
    """One folder a run trains on: ``name`` (the sequence's; None for a lone dataset folder)."""

    name: str | None
    ds: object
    fit: list[int]
    val: list[int]

    def record(self) -> dict:
        """What the run config and checkpoint say about it: its folder, rig and frames."""
        ds = self.ds
        return {"name": self.name, "root": str(ds.root), "kind": ds.kind, "grid": ds.grid.to_dict(),
                "cameras": [c.name for c in ds.cameras], "fit": list(self.fit), "val": list(self.val)}


@dataclass
class TrainData:
    """The parts of a run; ``collection`` is the collection's root (None: one dataset folder)."""

    root: Path
    parts: list[Part]
    collection: Path | None = None

    @property
    def fit_count(self) -> int:
        return sum(len(p.fit) for p in self.parts)

    def val_keys(self) -> list[int]:
        return [i * KEY_STRIDE + f for i, p in enumerate(self.parts) for f in p.val]

    def val_truth(self):
        """Ground truth of every part's validation frames, frames keyed as in :meth:`val_keys`."""
        import pandas as pd
        parts = []
        for i, p in enumerate(self.parts):
            if p.val:
                gt = p.ds.ground_truth(p.val)
                parts.append(gt.assign(frame=gt["frame"] + i * KEY_STRIDE))
        return pd.concat(parts, ignore_index=True) if parts else self.parts[0].ds.ground_truth([])


def open_source(root):
    """What ``root`` holds, read and checked before a run writes anything: a Collection (a folder
    with split files; each train sequence's Dataset read now) or a Dataset."""
    from mvbench.datasets.collection import load_collection, looks_like_collection
    if looks_like_collection(root):
        c = load_collection(root)
        train = c.split_frames("train")
        if not train:
            raise UsageError("the collection names no train frames (no train row of its split files gives any)",
                             c.split_files[0] if c.split_files else root)
        for name in train:
            c.sequence(name).dataset                     # noqa: B018  (read: its errors come now)
        return c
    from mvbench.datasets import load_dataset
    return load_dataset(root)


def _is_collection(source) -> bool:
    from mvbench.datasets.collection import Collection
    return isinstance(source, Collection)


def load_train_data(source, val_fraction: float, max_frames=None, state=None, path=None) -> TrainData:
    """The run's parts of ``source`` (:func:`open_source`); a resumed run's (``state``) frames,
    checked against ``source`` and ``max_frames``."""
    if _is_collection(source):
        parts = [Part(name, source.sequence(name).dataset, *_hold_out(frames, val_fraction))
                 for name, frames in source.split_frames("train").items()]
        data = TrainData(Path(source.root), parts, Path(source.root))
    else:
        data = TrainData(Path(source.root), [Part(None, source, *split_train_val(source.split("train"), val_fraction))])
    if state is not None:
        return _resumed(source, data, state, val_fraction, max_frames, path)
    if not any(p.val for p in data.parts):
        raise UsageError("no validation frames: every train sequence has a single train frame", data.root,
                         hint="give a sequence more train frames (its split file row)")
    return _thinned(data, max_frames) if max_frames else data


def _hold_out(frames: list[int], f: float) -> tuple[list[int], list[int]]:
    """(fit, val) of one sequence: its last round(f * n) frames validate (>= 1 when n >= 2)."""
    n = len(frames)
    n_val = 0 if n < 2 else min(n - 1, max(1, int(round(f * n))))
    return frames[:n - n_val], frames[n - n_val:]


def _thinned(data: TrainData, max_frames: int) -> TrainData:
    """``max_frames`` evenly spaced fit frames over all parts; one folder keeps the first
    ``max(2, max_frames // 4)`` validation frames, a collection that many evenly spaced."""
    fit = [(i, f) for i, p in enumerate(data.parts) for f in p.fit]
    pick = np.linspace(0, len(fit) - 1, min(int(max_frames), len(fit))).round().astype(int)
    keep = {fit[k] for k in sorted(set(pick.tolist()))}
    n_val = max(2, int(max_frames) // 4)
    if data.collection is None:
        val = {(0, f) for f in data.parts[0].val[:n_val]}
    else:
        every = [(i, f) for i, p in enumerate(data.parts) for f in p.val]
        idx = np.linspace(0, len(every) - 1, min(n_val, len(every))).round().astype(int)
        val = {every[k] for k in set(idx.tolist())}
    parts = [Part(p.name, p.ds, [f for f in p.fit if (i, f) in keep], [f for f in p.val if (i, f) in val])
             for i, p in enumerate(data.parts)]
    return TrainData(data.root, [p for p in parts if p.fit or p.val], data.collection)


def _resumed(source, data: TrainData, state: dict, val_fraction: float, max_frames, path) -> TrainData:
    """The resumed run's frames (from its checkpoint), on the same folders and sequences."""
    from mvbench.baseline.checkpoint import check_rig, frames_of, sequences_of
    seqs = sequences_of(state, path)
    if (seqs is None) != (data.collection is None):
        raise UsageError("the run was trained on " + ("a collection" if seqs is not None else "one dataset folder")
                         + ", not on " + ("a collection" if data.collection is not None else "a dataset folder"),
                         data.root, hint="resume on the run's own data")
    if seqs is None:
        check_rig(state, data.parts[0].ds)
        resumed = TrainData(data.root, [Part(None, data.parts[0].ds, frames_of(state, "fit_frames", path),
                                             frames_of(state, "val_frames", path))])
    else:
        by_name = {p.name: p for p in data.parts}
        missing = [s["name"] for s in seqs if s["name"] not in by_name]
        if missing:
            raise UsageError(f"the run trained on sequence {missing[0]}, which this collection does not train on",
                             data.root, hint="resume on the run's own collection")
        resumed = TrainData(data.root, [Part(s["name"], by_name[s["name"]].ds, s["fit"], s["val"]) for s in seqs],
                            data.collection)
    if max_frames is not None:
        fresh = load_train_data(source, val_fraction, max_frames)
        if [(p.name, p.fit, p.val) for p in fresh.parts] != [(p.name, p.fit, p.val) for p in resumed.parts]:
            raise UsageError(f"--max-frames {max_frames} selects other frames than the run's",
                             hint="a resumed run keeps its frames; drop --max-frames")
    return resumed


def check_source(source, cfg: dict) -> None:
    """Before a run writes anything: every folder's area is tiled by the config's pillars, and what
    a model for every rig cannot hold is refused (``--coverage`` is a static map of one rig's cameras)."""
    from mvbench.baseline.pipeline import pillar_grid_of
    if _is_collection(source):
        for name in source.split_frames("train"):
            pillar_grid_of(source.sequence(name).dataset, cfg)
    else:
        pillar_grid_of(source, cfg)
    if _is_collection(source) and cfg.get("coverage"):
        raise UsageError("--coverage is a static input of one rig (which cameras see each cell); a model trained "
                         "on a collection serves every rig of its sequences", source.root,
                         hint="drop --coverage, or train on one sequence folder")

