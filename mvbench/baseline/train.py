"""Training the MvCHM baseline: the run folder, the loop, validation (``baseline_train``).

``baseline_train(root, out)`` trains on ``root``: a dataset folder (its train split) or a GMVD
collection (its train sequences by its split files, each on its own grid and cameras:
:mod:`mvbench.baseline.data`). It writes into the folder ``out``: ``config.json`` (the resolved
config and the folders / sequences trained on), ``log.jsonl`` (one JSON line per epoch: loss, seconds, validation metrics at the best
threshold), ``last.pt`` (everything needed to resume), ``model.pt`` (the epoch with the best
validation MODA; what ``predict`` loads). Validation uses the last ``val_fraction`` of the
train split (contiguous frames; on a collection, of each sequence's), never the test split; the
decoding threshold is chosen there.
Under ``torchrun`` (WORLD_SIZE > 1) each process trains on its share of every batch's frames
with DistributedDataParallel; rank 0 validates and writes.

The configs live in :mod:`mvbench.baseline.config`, the per-frame pipeline in
:mod:`mvbench.baseline.pipeline`, checkpoints in :mod:`mvbench.baseline.checkpoint`.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mvbench.baseline.checkpoint import (CHECKPOINT_FORMAT, CHECKPOINT_VERSION, load_checkpoint, load_regressor,
                                         load_weights, save_checkpoint)
from mvbench.baseline.data import TrainData, check_source, load_train_data, open_source
from mvbench.baseline.config import CONFIGS, DEFAULT_CONFIG, check_number, make_config  # noqa: F401  (CONFIGS: re-exported)
from mvbench.baseline.pipeline import FramePipeline, box_seed, collate, heatmap, point_seed
from mvbench.bounds import MAX_SEED  # noqa: F401  (re-exported: the largest seed numpy and torch take)
from mvbench.datasets.layout import split_train_val  # noqa: F401  (re-exported: the rule lives with the splits)
from mvbench.errors import OutputExistsError, UsageError
from mvbench.extras import require
from mvbench.views.standing import StandingRegressor, projected_truth

#: the files a run folder holds
RUN_FILES = ("config.json", "log.jsonl", "last.pt", "model.pt")


def score(gt, pred, frames) -> dict:
    """The evaluator's strict metrics and counts at its default radius (0.5 m) on ``frames``."""
    from mvbench.evaluation.scoring import evaluate
    r = evaluate(gt, pred, frames=list(frames))
    return {**{k: float(v) for k, v in r.metrics.items()}, **{k: int(v) for k, v in r.counts.items()}}


def train_standing(data: TrainData, cfg: dict, seed: int, quiet: bool = False) -> StandingRegressor:
    """Fit the standing-point regressor on the boxes of the fit frames (the same box source and
    noise as the detector network sees) against the projected annotated positions; on a
    collection one regressor without view identity for every rig."""
    parts = []
    for p in data.parts:
        # standing 'oracle': boxes from a file or the detector come matched to the annotated people
        pipe = FramePipeline(p.ds, {**cfg, "standing": "oracle", "appearance": False}, detector_frames=p.fit)
        bs, vs, feet = [], [], []
        for f in p.fit:
            fb = pipe.boxes(f, box_seed(seed, 0))
            bs.append(fb.boxes); vs.append(fb.views)
            feet.append(projected_truth(p.ds.cameras, fb.views, fb.truth_xy))
        if bs:
            parts.append((np.concatenate(bs), np.concatenate(vs), p.ds.cameras, np.concatenate(feet)))
    reg = StandingRegressor(data.parts[0].ds.n_views if data.collection is None else 0)
    rep = reg.fit_many(parts, seed=seed)
    if not quiet:
        print(f"standing points: regressor on {rep['boxes']} boxes; held-out median error "
              f"{rep['median_px']:.1f} px (bottom centre {rep['median_px_bottom']:.1f} px)", file=sys.stderr)
    return reg


# ---- the loop ------------------------------------------------------------------------------
class _Progress:
    def __init__(self, total: int, label: str, quiet: bool):
        self.total, self.label, self.quiet = total, label, quiet
        self.t0 = time.perf_counter()
        self.tty = sys.stderr.isatty()
        self.last = 0.0

    def update(self, done: int, loss: float):
        if self.quiet:
            return
        now = time.perf_counter()
        if not (self.tty or now - self.last > 15 or done == self.total):
            return
        self.last = now
        rate = done / max(now - self.t0, 1e-9)
        eta = (self.total - done) / max(rate, 1e-9)
        bar = "#" * int(20 * done / self.total)
        msg = f"{self.label} [{bar:<20}] {done}/{self.total} loss {loss:.4f} {rate:.1f} fr/s ETA {eta:.0f}s"
        print(("\r" + msg) if self.tty else msg, end="" if self.tty and done < self.total else "\n",
              file=sys.stderr, flush=True)


def _dist_info():
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    return world, rank


def check_run_numbers(epochs=None, seed=0, max_frames=None, threads=None, lr=None) -> None:
    """UsageError for numbers that cannot drive a run (checked before anything is loaded)."""
    if epochs is not None:
        check_number("--epochs", epochs, 1, integer=True)
    check_number("--seed", seed, 0, MAX_SEED, integer=True)
    if max_frames is not None:
        check_number("--max-frames", max_frames, 1, integer=True)
    if threads is not None:
        check_number("--threads", threads, 1, integer=True)
    if lr is not None:
        check_number("--lr", lr, 0, lo_ok=False)


def _open_run(out, resume: bool, force: bool, rank: int):
    """(out, resume state or None): the run folder checked (and created by rank 0); the files
    the run will replace must be regular files or absent (checked now, not after an epoch)."""
    from mvbench.fileio import check_writable, prepare_dir
    if out is None:
        raise UsageError("no run folder given", hint="pass --out RUN")
    out = Path(out)
    if resume:
        last = out / "last.pt"
        if not last.exists() and not last.is_symlink():
            raise UsageError("nothing to resume", last, hint="train without --resume first")
        state = load_checkpoint(last, "checkpoint to resume")
    else:
        state = None
        if rank == 0 and out.is_dir() and any(out.iterdir()) and not force:
            raise OutputExistsError("run folder is not empty", out, hint="pass --resume to continue or --force to replace")
    if rank == 0:
        prepare_dir(out, what="run folder")
        for name in RUN_FILES:
            check_writable(out / name, force=True)
    return out, state


#: config keys -> the command-line options that set them (for messages)
_OPTION_OF = {"appearance": "--no-appearance", "standing": "--standing-point", "sample_rate": "--sample-rate",
              "noise": "--jitter/--miss/--false", "height": "--height", "boxes": "--boxes", "depth": "--depth",
              "coverage": "--coverage", "lr": "--lr"}


def _resume_config(state: dict, config, epochs, given: dict) -> dict:
    """A resumed run keeps its config: options that contradict it are refused, not ignored."""
    cfg = dict(state["config"])
    if config is not None and config != cfg.get("name"):
        raise UsageError(f"--config {config} differs from the run's config {cfg.get('name')!r}",
                         hint="a resumed run keeps its config; drop --config or start a new run")
    for key, value in given.items():
        if value is None:
            continue
        have = cfg.get(key)
        want = {**have, **value} if isinstance(have, dict) and isinstance(value, dict) else value
        if want != have:
            opt = _OPTION_OF.get(key, key)
            raise UsageError(f"{opt} {value!r} differs from the run's {have!r}",
                             hint="a resumed run keeps its config; drop the option or start a new run")
    if epochs is not None:
        cfg["epochs"] = int(epochs)
    return cfg


@dataclass
class _Trainer:
    """What one training run holds once built (see :func:`_build`); the loop only reads it."""

    data: TrainData
    cfg: dict
    pipes: list            # one FramePipeline per part (its own grid and cameras)
    regressor: StandingRegressor | None
    model: object
    net: object            # the model, or its DistributedDataParallel wrapper
    opt: object
    dev: object
    in_dim: int
    start_epoch: int
    best: dict


def _build(data: TrainData, cfg: dict, state, seed: int, quiet: bool, dev, rank: int, world: int,
           path) -> _Trainer:
    """Standing-point regressor, pipeline, network and optimiser (restored from ``state``)."""
    import torch

    from mvbench.baseline.model import build_model
    from mvbench.baseline.pillars import coverage_map, feature_dim
    torch.manual_seed(seed)
    regressor = None
    if cfg["standing"] == "learned":
        if state is not None and state.get("standing"):
            regressor = load_regressor(state, path)
        else:
            regressor = train_standing(data, cfg, seed, quiet or rank != 0)
    pipes = [FramePipeline(p.ds, cfg, regressor, detector_frames=p.fit) for p in data.parts]
    pg = pipes[0].pgrid
    in_dim = feature_dim(bool(cfg["appearance"]))
    cov = coverage_map(data.parts[0].ds.cameras, pg) if cfg.get("coverage") else None
    model = build_model(cfg, in_dim, pg.shape, cov).to(dev)
    opt = torch.optim.Adam(model.parameters(), lr=float(cfg["lr"]), weight_decay=float(cfg["wd"]))
    start_epoch, best = 0, {"MODA": -math.inf}
    if state is not None:
        load_weights(model, state["model"], path)
        load_weights(opt, state.get("optimizer"), path, "optimiser")
        start_epoch, best = int(state["epoch"]) + 1, state.get("best", best)
    net = model
    if world > 1:
        from torch.nn.parallel import DistributedDataParallel
        net = DistributedDataParallel(model, device_ids=[dev.index] if dev.type == "cuda" else None)
    return _Trainer(data, cfg, pipes, regressor, model, net, opt, dev, in_dim, start_epoch, best)


def _span(frames) -> list:
    """[first, last, count] of a frame list ([None, None, 0] when empty)."""
    return [frames[0], frames[-1], len(frames)] if frames else [None, None, 0]


def _write_run_config(out: Path, tr: _Trainer, seed: int) -> None:
    from mvbench.fileio import write_json, write_text
    d = tr.data
    doc = {"config": tr.cfg, "dataset": str(d.root), "seed": seed,
           "standing_report": tr.regressor.report if tr.regressor else None}
    if d.collection is None:
        p = d.parts[0]
        doc.update(kind=p.ds.kind, cameras=p.ds.camera_record, fit_frames=_span(p.fit), val_frames=_span(p.val))
    else:
        doc.update(kind=None, collection=str(d.collection), sequences=[
            {**{k: v for k, v in p.record().items() if k not in ("fit", "val")},
             "fit_frames": _span(p.fit), "val_frames": _span(p.val)} for p in d.parts])
    write_json(out / "config.json", doc, force=True)
    write_text(out / "log.jsonl", "", force=True)  # a new run starts a new log


def epoch_batches(data: TrainData, epoch: int, seed: int, size: int) -> list[tuple[int, list[int]]]:
    """(part, frames) batches of ``size`` frames of one epoch: each batch from one part (its own
    pillar grid); one folder's frames in one shuffled order, a collection's parts each shuffled,
    cut, and the batches shuffled."""
    rng = np.random.default_rng
    if len(data.parts) == 1:
        order = rng([seed, epoch]).permutation(data.parts[0].fit).tolist()
        return [(0, order[b:b + size]) for b in range(0, len(order), size)]
    batches = []
    for i, p in enumerate(data.parts):
        order = rng([seed, epoch, i]).permutation(p.fit).tolist()
        batches += [(i, order[b:b + size]) for b in range(0, len(order), size)]
    return [batches[k] for k in rng([seed, epoch, len(data.parts)]).permutation(len(batches))]


def _train_epoch(tr: _Trainer, epoch: int, seed: int, rank: int, world: int, quiet: bool) -> list[float]:
    """One pass over the fit frames (this process's share of each batch); the batch losses."""
    import torch

    from mvbench.baseline.targets import focal_loss
    cfg, dev = tr.cfg, tr.dev
    batch = int(cfg["batch"])
    tr.model.train()
    batches = epoch_batches(tr.data, epoch, seed, batch * world)
    total = tr.data.fit_count
    prog = _Progress(total, f"epoch {epoch + 1}/{cfg['epochs']}", quiet or rank != 0)
    losses, done = [], 0
    for i, frames in batches:
        done += len(frames)
        # every process takes a share, so that none skips a step its peers take (a short last batch)
        chunk = frames[rank::world] or frames[rank % len(frames):][:1]
        pipe = tr.pipes[i]
        pg = pipe.pgrid
        samples = [pipe.sample(f, box_seed(seed, epoch), [seed, epoch, f]) for f in chunk]
        feats, index = collate([s[0] for s in samples], pg.n_cells)
        target = torch.from_numpy(np.stack([s[1] for s in samples])).to(dev)
        logits = tr.net(feats.to(dev), index.to(dev), len(samples), pg.shape)
        loss = focal_loss(logits, target, normalise=cfg["loss_norm"])
        tr.opt.zero_grad(set_to_none=True)
        loss.backward()
        tr.opt.step()
        losses.append(float(loss.detach()))
        prog.update(done, float(np.mean(losses[-20:])))
    return losses


def _rig_record(tr: _Trainer) -> dict:
    """The checkpoint's rig and frames: one folder's grid, pillar grid, cameras and frames, or a
    collection's sequences (the model is then rig-agnostic: no grid, pillar grid or camera count)."""
    d = tr.data
    if d.collection is None:
        p = d.parts[0]
        return {"pillar_grid": tr.pipes[0].pgrid.to_dict(), "grid": p.ds.grid.to_dict(), "kind": p.ds.kind,
                "n_views": p.ds.n_views, "cameras": p.ds.camera_record, "fit_frames": p.fit, "val_frames": p.val, "dataset": str(p.ds.root)}
    return {"pillar_grid": None, "grid": None, "kind": None, "n_views": None,
            "sequences": [p.record() for p in d.parts], "dataset": str(d.root)}


def _finish_epoch(tr: _Trainer, out: Path, epoch: int, losses, t0: float, seed: int, gt_val, quiet: bool) -> None:
    """Rank 0: validate, write last.pt (and model.pt when validation MODA improved), log."""
    from mvbench.fileio import read_text, write_text
    metrics = validate(tr.model, tr.pipes, tr.data, gt_val, tr.cfg, seed, tr.dev)
    rec = {"epoch": epoch + 1, "loss": float(np.mean(losses)) if losses else None,
           "seconds": round(time.perf_counter() - t0, 1), "val": metrics,
           "peak_rss_mib": _peak_rss_mib()}
    improved = metrics["MODA"] > tr.best["MODA"]
    if improved:
        tr.best = {**metrics, "epoch": epoch + 1}
    ckpt = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, "config": tr.cfg, **_rig_record(tr),
            "in_dim": tr.in_dim, "model": tr.model.state_dict(), "optimizer": tr.opt.state_dict(), "epoch": epoch,
            "standing": tr.regressor.state() if tr.regressor else None, "threshold": metrics["threshold"],
            "val": metrics, "best": tr.best, "seed": seed}
    save_checkpoint(ckpt, out / "last.pt")
    if improved:
        save_checkpoint({k: v for k, v in ckpt.items() if k != "optimizer"}, out / "model.pt")
    log = out / "log.jsonl"
    before = read_text(log, "training log") if log.exists() or log.is_symlink() else ""
    write_text(log, before + json.dumps(rec, sort_keys=True) + "\n", force=True)
    if not quiet:
        print(f"epoch {epoch + 1}: loss {rec['loss']:.4f}, val MODA {metrics['MODA']:.1f} MODP "
              f"{metrics['MODP']:.1f} P {metrics['precision']:.1f} R {metrics['recall']:.1f} "
              f"at threshold {metrics['threshold']:.2f} ({rec['seconds']:.0f} s)"
              + (" *best*" if improved else ""), file=sys.stderr)


def baseline_train(root, out=None, config: str | None = None, epochs: int | None = None, seed: int = 0,
                   no_appearance: bool = False, depth: str | None = None, sample_rate: float | None = None,
                   height: str | None = None, standing: str | None = None, jitter: float | None = None,
                   miss: float | None = None, false: float | None = None, boxes: str | None = None,
                   coverage: bool | None = None, lr: float | None = None, max_frames: int | None = None,
                   resume: bool = False, force: bool = False, device: str | None = None,
                   threads: int | None = None, quiet: bool = False, cameras=None, **overrides) -> Path:
    """Train the baseline on ``root``'s train split (a dataset folder) or train sequences (a GMVD
    collection: each sequence on its own grid and cameras) into the run folder ``out``; returns
    ``out/model.pt``. ``config``: a name of :data:`CONFIGS` (default 'cpu'; with ``resume``
    the run's own); the other options override its fields (None: the config's); ``overrides``:
    any other config field (e.g. ``batch=4``). ``cameras`` (one folder: '2,4,5,6' or names): the
    network sees only those views (the ground truth stays every annotated person); the run config
    and checkpoint record them."""
    require("mvbench baseline train", "torch")
    check_run_numbers(epochs, seed, max_frames, threads, lr)
    noise = {k: v for k, v in (("jitter", jitter), ("miss", miss), ("false", false)) if v is not None}
    given = dict(appearance=False if no_appearance else None, standing=standing, height=height,
                 sample_rate=sample_rate, boxes=boxes, depth=depth, noise=noise or None, coverage=coverage,
                 lr=lr, **overrides)
    cfg = None if resume else make_config(config or DEFAULT_CONFIG, epochs=epochs, **given)
    from mvbench.baseline.model import select_device
    world, rank = _dist_info()
    dev = select_device(device, threads, distributed=world > 1)
    from mvbench.baseline.cameras import train_source
    source = train_source(open_source(root), cameras)
    if cfg is not None:
        check_source(source, cfg)
    out, state = _open_run(out, resume, force, rank)
    if state is not None:
        source = train_source(open_source(root), cameras, state)
    if state is not None:
        cfg = _resume_config(state, config, epochs, given)
    data = load_train_data(source, cfg["val_fraction"], max_frames, state, out / "last.pt")
    tr = _build(data, cfg, state, seed, quiet, dev, rank, world, out / "last.pt")
    if rank == 0 and state is None:
        _write_run_config(out, tr, seed)
    gt_val = data.val_truth()
    for epoch in range(tr.start_epoch, int(cfg["epochs"])):
        t0 = time.perf_counter()
        losses = _train_epoch(tr, epoch, seed, rank, world, quiet)
        if rank == 0:
            _finish_epoch(tr, out, epoch, losses, t0, seed, gt_val, quiet)
        if world > 1:
            import torch.distributed as dist
            dist.barrier()
    if rank == 0:
        _warn_if_blind(tr, data.fit_count)
    if world > 1:
        import torch.distributed as dist
        dist.destroy_process_group()
    return out / "model.pt"


#: the name the Python API has always had
train = baseline_train


def _peak_rss_mib() -> float | None:
    """Peak resident memory of this process so far (MiB), where the platform reports it."""
    try:
        import resource
        kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return round(kb / (1024 * 1024) if sys.platform == "darwin" else kb / 1024, 1)
    except (ImportError, OSError):
        return None


def heatmaps(model, pipe: FramePipeline, frames, seed: int, dev, split_tag="val") -> list[np.ndarray]:
    """Sigmoid heatmaps (nx, ny) of frames (model in eval mode, fixed box noise)."""
    model.eval()
    return [heatmap(model, pipe, f, box_seed(seed, split_tag), point_seed(seed, split_tag, f), dev) for f in frames]


def validate(model, pipes, data: TrainData, gt, cfg: dict, seed: int, dev) -> dict:
    """Strict MODA/MODP/P/R on every part's validation frames (pooled; frames keyed as in
    :meth:`TrainData.val_keys`, ``gt`` = :meth:`TrainData.val_truth`) at the best of ``cfg['thresholds']``."""
    from mvbench.baseline.decode import decode, detections_table
    probs = [(pipe.pgrid, p) for pipe, part in zip(pipes, data.parts)
             for p in heatmaps(model, pipe, part.val, seed, dev, "val")]
    frames = data.val_keys()
    best, most = None, 0
    for t in cfg["thresholds"]:
        dets = [decode(p, pg, t, cfg["nms"], cfg["refine"]) for pg, p in probs]
        pred = detections_table(frames, [d[0] for d in dets], [d[1] for d in dets])
        m = score(gt, pred, frames)
        most = max(most, m["N_pred"])
        if best is None or m["MODA"] > best["MODA"]:
            best = {**m, "threshold": float(t)}
    return {**best, "max_detections": int(most)}


def _warn_if_blind(tr: _Trainer, n_fit: int) -> None:
    """Say loudly when the kept model (model.pt) never detected anything on validation."""
    from mvbench.baseline.checkpoint import blind_model_message, detected_nothing
    if detected_nothing(tr.best):
        print(f"mvbench: warning: model.pt (epoch {tr.best.get('epoch')}): "
              + blind_model_message(tr.best, tr.cfg["epochs"], n_fit), file=sys.stderr)
