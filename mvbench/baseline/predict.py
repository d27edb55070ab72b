"""Running a trained baseline: checkpoint -> detections in metres -> an mvbench detection file.

A checkpoint of a run on a collection is rig-agnostic and predicts on any folder on the folder's
own pillar grid (:mod:`mvbench.baseline.checkpoint`); one of a run on one folder does too, with
a warning saying what differs from its training rig (grid, camera count), the box bottoms as
standing points where its learned regressor knows the training cameras by identity, and a
refusal only for ``--coverage`` models (a static map of the training cameras). ``ROOT`` may be a collection: the sequences of ``--split``
by its split files, written as one CSV with a ``sequence`` column.
"""
from __future__ import annotations

import time

import numpy as np

from mvbench.errors import DataError, UsageError
from mvbench.extras import require

#: the splits a prediction can cover (see :meth:`mvbench.datasets.Dataset.split`)
SPLITS = ("train", "test", "all")


class Predictor:
    """A loaded checkpoint: ``predict_frame(ds, frame)`` -> (xy (k, 2) metres, scores (k,)).
    ``pgrid``: the training folder's pillar grid (None for a rig-agnostic checkpoint: each
    folder's own, ``pipeline(ds).pgrid``)."""

    def __init__(self, ckpt: dict, device: str | None = None, path=None, **overrides):
        import torch

        from mvbench.baseline.checkpoint import load_regressor, load_weights
        from mvbench.baseline.config import make_config
        from mvbench.baseline.model import build_model
        from mvbench.baseline.pillars import PillarGrid
        self.ckpt, self.path = ckpt, path
        cfg = dict(ckpt["config"])
        over = {k: v for k, v in overrides.items() if v is not None}
        if "noise" in over:
            over["noise"] = {**cfg["noise"], **over["noise"]}
        base = cfg.pop("name", "cpu")
        self.config = make_config(base, **{**cfg, **over})
        if self.config["standing"] == "learned" and not ckpt.get("standing"):
            raise UsageError("this checkpoint has no learned standing-point regressor",
                             hint="use --standing-point bottom or oracle, or train with learned")
        if bool(self.config["appearance"]) != bool(cfg["appearance"]):
            raise UsageError("appearance features must match training (the network's input differs)")
        self.regressor = load_regressor(ckpt, path) if ckpt.get("standing") else None
        self.pgrid = None
        if ckpt.get("sequences") is None:
            try:
                self.pgrid = PillarGrid.from_dict(ckpt["pillar_grid"])
            except (KeyError, TypeError, ValueError) as e:
                raise DataError(f"the checkpoint's pillar grid is damaged ({type(e).__name__})", path) from None
        elif self.config.get("coverage"):
            raise DataError("a collection's checkpoint with coverage channels (one rig's) is inconsistent", path)
        self.device = torch.device(device or "cpu")
        cov = None
        if self.config.get("coverage"):  # the buffer's values come from the state dict
            cov = np.zeros((2, *self.pgrid.shape), np.float32)
        # a rig-agnostic network gets each folder's pillar grid at every call (its built shape is unused)
        shape = self.pgrid.shape if self.pgrid is not None else (1, 1)
        self.model = build_model(self.config, ckpt["in_dim"], shape, cov).to(self.device)
        load_weights(self.model, ckpt["model"], path)
        self.model.eval()
        self.threshold = float(ckpt["threshold"])
        self._pipes: dict = {}
        #: what differs from training (other cameras than the run's), once each
        self.notes: list[str] = []

    @classmethod
    def from_checkpoint(cls, path, device: str | None = None, **overrides) -> "Predictor":
        from mvbench.baseline.checkpoint import load_checkpoint
        return cls(load_checkpoint(path), device, path=path, **overrides)

    def pipeline(self, ds):
        """The frame pipeline of ``ds`` (built once per dataset; its rig checked)."""
        from mvbench.baseline.checkpoint import rig_difference
        from mvbench.baseline.pipeline import FramePipeline
        pipe = self._pipes.get(id(ds))
        if pipe is None or pipe.ds is not ds:
            from mvbench.baseline.cameras import SlotRegressor, camera_plan, trained_cameras
            other = rig_difference(self.ckpt, ds)
            if other:
                config, reg = self._other_rig(ds, other)
            else:
                config = self.config
                slots, note = camera_plan(self.ckpt, self.config, ds)
                if note and note not in self.notes:
                    self.notes.append(note)
                reg = self.regressor if slots is None else SlotRegressor(self.regressor, slots,
                                                                          len(trained_cameras(self.ckpt)[0]))
            # the classical detector's background model comes from the training frames, as in training
            pipe = FramePipeline(ds, config, reg, detector_frames=self.fit_frames(ds) or None)
            if self.pgrid is not None and not other and pipe.pgrid != self.pgrid:
                raise DataError("the checkpoint's pillar grid does not match its config and ground grid",
                                self.path)
            self._pipes = {id(ds): pipe}        # one dataset at a time: a collection's sequences in turn
        return pipe

    def _other_rig(self, ds, other: str):
        """(config, standing-point regressor) for a folder of another rig than a one-folder
        training's (new-scene generalization): the cardboards and pillars are computed from the
        folder's own cameras and the network runs on its own pillar grid at the training pillar
        size; what cannot follow the rig is replaced or refused, and the warning says so."""
        if self.config.get("coverage"):
            raise UsageError(f"{other}: the model has --coverage channels, a static map of its training rig's cameras",
                             ds.root, hint="train without --coverage (or on a collection) to predict on other rigs")
        config, reg, swap = self.config, self.regressor, ""
        if self.config["standing"] == "learned" and int((self.ckpt.get("standing") or {}).get("n_views", 0) or 0) > 0:
            config, reg = {**self.config, "standing": "bottom"}, None
            swap = ("; standing points are the box bottoms (the learned regressor knows the training cameras by "
                    "identity; --standing-point oracle or bottom chooses)")
        note = (f"predicting on another rig than training's ({other}): the network runs on this folder's pillar grid "
                f"at the training pillar size{swap}; the threshold was chosen on the training rig's validation frames")
        if note not in self.notes:
            self.notes.append(note)
        return config, reg

    def fit_frames(self, ds=None) -> list[int]:
        """The training frames recorded in the checkpoint ([] when absent or damaged); a
        collection's: those of the sequence whose folder is ``ds``'s ([] for any other)."""
        from pathlib import Path

        from mvbench.baseline.checkpoint import frames_of, sequences_of
        try:
            seqs = sequences_of(self.ckpt, self.path)
            if seqs is None:
                return frames_of(self.ckpt, "fit_frames", self.path)
        except DataError:
            return []
        if ds is None:
            return []
        here = Path(ds.root).resolve()
        return next((list(q["fit"]) for q in seqs if Path(q["root"]).resolve() == here), [])

    def heatmap(self, ds, frame: int, seed: int = 0) -> np.ndarray:
        from mvbench.baseline.pipeline import box_seed, heatmap, point_seed
        return heatmap(self.model, self.pipeline(ds), frame, box_seed(seed, "test"), point_seed(seed, "test", frame),
                       self.device)

    def predict_frame(self, ds, frame: int, seed: int = 0, threshold: float | None = None):
        from mvbench.baseline.decode import decode
        prob = self.heatmap(ds, frame, seed)
        return decode(prob, self.pipeline(ds).pgrid, self.threshold if threshold is None else threshold,
                      self.config["nms"], self.config["refine"])


def _frame_list(frames) -> list[int]:
    """Frame numbers given by a Python caller, as ints (whole numbers only)."""
    from mvbench.baseline.config import check_number
    try:
        return [check_number("frame", f, integer=True) for f in frames]
    except TypeError:
        raise UsageError(f"frames must be a list of frame numbers, got {frames!r}") from None


def _check_predict_args(ckpt, split, out, threshold, seed, threads, force, root=None):
    """UsageError for arguments that cannot be predicted with (before anything is loaded)."""
    from mvbench.baseline.config import check_number
    from mvbench.baseline.train import MAX_SEED
    from mvbench.fileio import check_outputs
    if ckpt is None:
        raise UsageError("no checkpoint given", hint="pass --ckpt RUN/model.pt")
    if split not in SPLITS:
        raise UsageError(f"unknown split {split!r}", hint="use " + ", ".join(SPLITS))
    if threshold is not None:
        check_number("--threshold", threshold, 0, 1)
    check_number("--seed", seed, 0, MAX_SEED, integer=True)
    if threads is not None:
        check_number("--threads", threads, 1, integer=True)
    check_outputs({"--out": out}, {"--ckpt": ckpt, "ROOT": root}, force)


def baseline_predict(root, ckpt=None, split: str = "test", out=None, threshold: float | None = None,
                     seed: int = 0, depth: str | None = None, sample_rate: float | None = None,
                     height: str | None = None, standing: str | None = None, jitter: float | None = None,
                     miss: float | None = None, false: float | None = None, boxes: str | None = None,
                     force: bool = False, device: str | None = None, threads: int | None = None,
                     frames=None, noise: dict | None = None, all_scores: bool = False, cameras=None):
    """Detections (DataFrame frame, x, y, score; metres) of ``split`` (or of ``frames``) by the
    checkpoint ``ckpt``; written to ``out`` when given ('.txt' = the field's grid text, '.json' =
    mvbench JSON, '-' = CSV on standard output, else CSV in metres). ``root`` is a dataset folder
    or a GMVD collection: then the frames of ``split`` of each of its sequences (by its split
    files), a first column ``sequence`` and CSV only (sequence,frame,x,y,score; each sequence in
    its own world frame). ``jitter`` / ``miss`` / ``false`` (or a ``noise`` dict) override the
    oracle's box noise; None keeps the checkpoint's. ``all_scores``: every heatmap peak with
    probability >= ``decode.ALL_SCORES_FLOOR``, with its score (a '.txt' file gets a 4th column,
    the score), for AP and the threshold protocol of ``mvbench eval`` instead of the peaks above
    the chosen threshold. ``cameras`` (one folder: '1,3,5,7' or names): the model sees only those
    views (default: the run's training cameras); other cameras than training's work where the
    model does not know its cameras by identity (mvbench.baseline.cameras), and
    ``attrs['notes']`` says what differs."""
    _check_predict_args(ckpt, split, out, threshold, seed, threads, force, root)
    if all_scores and threshold is not None:
        raise UsageError("--all-scores and --threshold exclude each other",
                         hint="--all-scores keeps every peak; mvbench eval --threshold scores it at one")
    require("mvbench baseline predict", "torch")
    frames = None if frames is None else _frame_list(frames)
    from mvbench.baseline.decode import ALL_SCORES_FLOOR, write_predictions, write_sequence_predictions
    from mvbench.baseline.model import select_device
    jobs = _jobs(root, split, frames, out)
    dev = select_device(device or "cpu", threads)
    noise = {**(noise or {}), **{k: v for k, v in (("jitter", jitter), ("miss", miss), ("false", false))
                                 if v is not None}}
    pred = Predictor.from_checkpoint(ckpt, dev, standing=standing, height=height, sample_rate=sample_rate,
                                     depth=depth, boxes=boxes, noise=noise or None)
    jobs = _with_cameras(jobs, pred.ckpt, cameras)
    if all_scores:
        threshold = ALL_SCORES_FLOOR
    t0 = time.perf_counter()
    df, overlap = _predict_jobs(pred, jobs, seed, threshold)
    _warn_if_blind(pred, ckpt)                   # once it ran: an error stays the only line
    df.attrs.update({"seconds": time.perf_counter() - t0, "frames": sum(len(j[2]) for j in jobs),
                     "threshold": pred.threshold if threshold is None else threshold, "all_scores": bool(all_scores),
                     "trained_on_these_frames": overlap, "notes": list(pred.notes),
                     "cameras": jobs[0][1].camera_record if jobs[0][0] is None else None})
    if out is not None:
        if jobs[0][0] is None:
            write_predictions(df, out, force=force, grid=jobs[0][1].grid, text_score=bool(all_scores))
        else:
            write_sequence_predictions(df, out, force=force)
    return df


def _jobs(root, split: str, frames, out) -> list[tuple]:
    """[(sequence name or None, Dataset, frames)]: a dataset folder's ``split`` (or ``frames``), or
    each sequence of a collection with frames of ``split`` (by its split files)."""
    from pathlib import Path

    from mvbench.datasets import load_dataset
    from mvbench.datasets.collection import load_collection, looks_like_collection
    if not looks_like_collection(root):
        ds = load_dataset(root)
        return [(None, ds, ds.split(split) if frames is None else frames)]
    if frames is not None:
        raise UsageError("frames= names frames of one dataset folder, not of a collection", root,
                         hint="predict one sequence folder, or give split=")
    if out is not None and Path(out).suffix.lower() in (".txt", ".json"):
        raise UsageError("a collection's predictions are one CSV with a sequence column (sequence,frame,x,y,score)",
                         out, hint="name a .csv file (or '-')")
    c = load_collection(root)
    jobs = [(name, c.sequence(name).dataset, fr) for name, fr in c.split_frames(split).items()]
    if not jobs:
        raise UsageError(f"the collection has no {split} frames (no {split} row of its split files gives any)", root)
    return jobs


def _with_cameras(jobs, ckpt: dict, cameras) -> list[tuple]:
    """The jobs' folder seen by ``cameras`` (default: the run's training cameras)."""
    from mvbench.baseline.cameras import default_cameras
    if jobs[0][0] is not None:
        if cameras is None:
            return jobs
        from mvbench.datasets.collection import check_numbers_on_one_rig, sequence_error
        from mvbench.errors import MvbenchError
        check_numbers_on_one_rig([tuple(c.name for c in ds.cameras) for _, ds, _ in jobs], cameras)
        out = []
        for name, ds, fr in jobs:
            try:
                out.append((name, ds.with_cameras(cameras), fr))
            except MvbenchError as e:
                raise sequence_error(e, name, ds.root) from None
        return out
    _, ds, fr = jobs[0]
    return [(None, default_cameras(ckpt, ds) if cameras is None else ds.with_cameras(cameras), fr)]


def _predict_jobs(pred: Predictor, jobs, seed: int, threshold) -> tuple["pd.DataFrame", int]:
    """(detections of every job, sequence column first for a collection; frames trained on)."""
    import pandas as pd

    from mvbench.baseline.decode import detections_table
    tables, overlap = [], 0
    for name, ds, frames in jobs:
        overlap += len(set(frames) & set(pred.fit_frames(ds)))
        xys, scores = [], []
        for f in frames:
            xy, s = pred.predict_frame(ds, f, seed, threshold)
            xys.append(xy); scores.append(s)
        df = detections_table(frames, xys, scores)
        if name is not None:
            df.insert(0, "sequence", name)
        tables.append(df)
    return (tables[0] if len(tables) == 1 and jobs[0][0] is None else pd.concat(tables, ignore_index=True)), overlap


def _warn_if_blind(pred: Predictor, path) -> None:
    """A checkpoint whose validation never detected anything predicts (almost) nothing: say so."""
    import sys

    from mvbench.baseline.checkpoint import blind_model_message, detected_nothing
    val = pred.ckpt.get("val")
    if detected_nothing(val):
        fit = pred.fit_frames() or [f for q in (pred.ckpt.get("sequences") or []) for f in q.get("fit", [])]
        print(f"mvbench: warning: {path}: " + blind_model_message(val, pred.config.get("epochs"), len(fit) or None),
              file=sys.stderr)


#: the name the Python API has always had
predict = baseline_predict
