"""Running a trained baseline: checkpoint -> detections in metres -> an mvbench detection file."""
from __future__ import annotations

import time

import numpy as np

from mvbench.errors import DataError, UsageError
from mvbench.extras import require

#: the splits a prediction can cover (see :meth:`mvbench.datasets.Dataset.split`)
SPLITS = ("train", "test", "all")


class Predictor:
    """A loaded checkpoint: ``predict_frame(ds, frame)`` -> (xy (k, 2) metres, scores (k,))."""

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
        try:
            self.pgrid = PillarGrid.from_dict(ckpt["pillar_grid"])
        except (KeyError, TypeError, ValueError) as e:
            raise DataError(f"the checkpoint's pillar grid is damaged ({type(e).__name__})", path) from None
        self.device = torch.device(device or "cpu")
        cov = None
        if self.config.get("coverage"):  # the buffer's values come from the state dict
            cov = np.zeros((2, *self.pgrid.shape), np.float32)
        self.model = build_model(self.config, ckpt["in_dim"], self.pgrid.shape, cov).to(self.device)
        load_weights(self.model, ckpt["model"], path)
        self.model.eval()
        self.threshold = float(ckpt["threshold"])
        self._pipe = None

    @classmethod
    def from_checkpoint(cls, path, device: str | None = None, **overrides) -> "Predictor":
        from mvbench.baseline.checkpoint import load_checkpoint
        return cls(load_checkpoint(path), device, path=path, **overrides)

    def pipeline(self, ds):
        from mvbench.baseline.checkpoint import check_rig
        from mvbench.baseline.pipeline import FramePipeline
        if self._pipe is None or self._pipe.ds is not ds:
            check_rig(self.ckpt, ds)
            # the classical detector's background model comes from the training frames, as in training
            pipe = FramePipeline(ds, self.config, self.regressor, detector_frames=self.fit_frames() or None)
            if pipe.pgrid != self.pgrid:
                raise DataError("the checkpoint's pillar grid does not match its config and ground grid",
                                self.path)
            self._pipe = pipe
        return self._pipe

    def fit_frames(self) -> list[int]:
        """The training frames recorded in the checkpoint ([] when absent or damaged)."""
        from mvbench.baseline.checkpoint import frames_of
        try:
            return frames_of(self.ckpt, "fit_frames", self.path)
        except DataError:
            return []

    def heatmap(self, ds, frame: int, seed: int = 0) -> np.ndarray:
        from mvbench.baseline.pipeline import box_seed, heatmap, point_seed
        return heatmap(self.model, self.pipeline(ds), frame, box_seed(seed, "test"), point_seed(seed, "test", frame),
                       self.device)

    def predict_frame(self, ds, frame: int, seed: int = 0, threshold: float | None = None):
        from mvbench.baseline.decode import decode
        prob = self.heatmap(ds, frame, seed)
        return decode(prob, self.pgrid, self.threshold if threshold is None else threshold,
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
                     frames=None, noise: dict | None = None, all_scores: bool = False):
    """Detections (DataFrame frame, x, y, score; metres) of ``split`` (or of ``frames``) by the
    checkpoint ``ckpt``; written to ``out`` when given ('.txt' = the field's grid text, '.json' =
    mvbench JSON, '-' = CSV on standard output, else CSV in metres). ``jitter`` / ``miss`` /
    ``false`` (or a ``noise`` dict) override the oracle's box noise; None keeps the checkpoint's.
    ``all_scores``: every heatmap peak with probability >= ``decode.ALL_SCORES_FLOOR``, with its
    score (a '.txt' file gets a 4th column, the score), for AP and the threshold protocol of
    ``mvbench eval`` instead of the peaks above the chosen threshold."""
    _check_predict_args(ckpt, split, out, threshold, seed, threads, force, root)
    if all_scores and threshold is not None:
        raise UsageError("--all-scores and --threshold exclude each other",
                         hint="--all-scores keeps every peak; mvbench eval --threshold scores it at one")
    require("mvbench baseline predict", "torch")
    frames = None if frames is None else _frame_list(frames)
    from mvbench.baseline.decode import ALL_SCORES_FLOOR, detections_table, write_predictions
    from mvbench.baseline.model import select_device
    from mvbench.datasets import load_dataset
    dev = select_device(device or "cpu", threads)
    noise = {**(noise or {}), **{k: v for k, v in (("jitter", jitter), ("miss", miss), ("false", false))
                                 if v is not None}}
    ds = load_dataset(root)
    pred = Predictor.from_checkpoint(ckpt, dev, standing=standing, height=height, sample_rate=sample_rate,
                                     depth=depth, boxes=boxes, noise=noise or None)
    frames = ds.split(split) if frames is None else frames
    overlap = set(frames) & set(pred.fit_frames())
    xys, scores = [], []
    if all_scores:
        threshold = ALL_SCORES_FLOOR
    t0 = time.perf_counter()
    for f in frames:
        xy, s = pred.predict_frame(ds, f, seed, threshold)
        xys.append(xy); scores.append(s)
    df = detections_table(frames, xys, scores)
    _warn_if_blind(pred, ckpt)                   # once it ran: an error stays the only line
    df.attrs.update({"seconds": time.perf_counter() - t0, "frames": len(frames),
                     "threshold": pred.threshold if threshold is None else threshold, "all_scores": bool(all_scores),
                     "trained_on_these_frames": len(overlap)})
    if out is not None:
        write_predictions(df, out, force=force, grid=ds.grid, text_score=bool(all_scores))
    return df


def _warn_if_blind(pred: Predictor, path) -> None:
    """A checkpoint whose validation never detected anything predicts (almost) nothing: say so."""
    import sys

    from mvbench.baseline.checkpoint import blind_model_message, detected_nothing
    val = pred.ckpt.get("val")
    if detected_nothing(val):
        fit = pred.fit_frames()
        print(f"mvbench: warning: {path}: " + blind_model_message(val, pred.config.get("epochs"), len(fit) or None),
              file=sys.stderr)


#: the name the Python API has always had
predict = baseline_predict
