"""Baseline checkpoints: written atomically through :mod:`mvbench.fileio`, read with checks.

A checkpoint is a torch-saved dict with ``format`` = :data:`CHECKPOINT_FORMAT`, ``version``,
the resolved ``config``, the pillar and ground grids, the network's ``model`` state and (in
``last.pt``) the optimiser's. Loading uses torch's ``weights_only`` unpickler (tensors and plain
containers only: a checkpoint cannot run code), and anything that is not such a dict — a
truncated file, a JSON file, another program's checkpoint, weights that do not fit their
config — is a DataError naming the file.

A run on one dataset folder records that folder's ``grid``, ``pillar_grid`` and ``n_views`` and
predicts only on that rig; a run on a collection records ``sequences`` (each with its folder, grid,
cameras and frames) and None for the three: its model is rig-agnostic (a fully convolutional BEV
head on each folder's own pillar grid; a standing-point regressor without view identity), so it
predicts on any folder whose area its pillar size tiles.
"""
from __future__ import annotations

from mvbench.errors import DataError, MvbenchError

CHECKPOINT_FORMAT = "mvbench-mvchm"
CHECKPOINT_VERSION = 1
#: keys every checkpoint holds (``optimizer`` only in last.pt)
REQUIRED = ("config", "pillar_grid", "grid", "in_dim", "model", "epoch", "threshold", "n_views")


def save_checkpoint(obj: dict, path) -> None:
    """torch.save ``obj`` to ``path`` atomically (a regular file or a new path; replaced if present)."""
    import torch

    from mvbench.fileio import atomic_open
    with atomic_open(path, "wb", force=True) as f:
        torch.save(obj, f)


def _numpy_scalars() -> list:
    """The numpy globals a checkpoint may hold (numbers such as the validation thresholds)."""
    import numpy as np
    kinds = (np.float64, np.float32, np.int64, np.int32, np.bool_)
    return [np.float64(0).__reduce__()[0], np.dtype, *(type(np.dtype(k)) for k in kinds)]


def load_checkpoint(path, what: str = "checkpoint") -> dict:
    """The checkpoint dict at ``path``, checked; DataError / UsageError naming the file otherwise."""
    import torch

    from mvbench.fileio import check_readable
    p = check_readable(path, what)
    try:
        with torch.serialization.safe_globals(_numpy_scalars()):
            ckpt = torch.load(p, map_location="cpu", weights_only=True)
    except MvbenchError:
        raise
    except Exception as e:  # torch raises many types for a damaged or foreign file
        raise DataError(f"cannot read {what}: not a torch checkpoint or damaged ({type(e).__name__})", p,
                        hint="pass RUN/model.pt written by `mvbench baseline train`") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != CHECKPOINT_FORMAT:
        raise DataError("not an mvbench baseline checkpoint", p,
                        hint="pass RUN/model.pt written by `mvbench baseline train`")
    if ckpt.get("version") != CHECKPOINT_VERSION:
        raise DataError(f"checkpoint version {ckpt.get('version')!r} is not supported (this mvbench reads "
                        f"version {CHECKPOINT_VERSION})", p)
    missing = [k for k in REQUIRED if k not in ckpt]
    if missing or not isinstance(ckpt["config"], dict):
        raise DataError(f"checkpoint lacks {', '.join(missing) or 'a config'}", p)
    from mvbench.baseline.config import check_config, check_number
    try:
        check_config(ckpt["config"])
        check_number("threshold", ckpt["threshold"], 0, 1)
        check_number("epoch", ckpt["epoch"], 0, integer=True)
        if sequences_of(ckpt, p) is None:
            check_number("n_views", ckpt["n_views"], 1, 1000, integer=True)
            if not isinstance(ckpt["grid"], dict):
                raise DataError("the network's grid is damaged", p)
            _check_pillar_grid(ckpt["pillar_grid"])
        if ckpt["in_dim"] not in (6, 9) or not isinstance(ckpt["model"], dict):
            raise DataError("the network's input size or weights are damaged", p)
    except (KeyError, TypeError) as e:
        raise DataError(f"checkpoint config is incomplete ({type(e).__name__}: {e})", p) from None
    except DataError:
        raise
    except MvbenchError as e:
        raise DataError(f"checkpoint is invalid: {e.detail}", p) from None
    return ckpt


def _check_pillar_grid(d) -> None:
    """UsageError unless ``d`` is a pillar grid of finite numbers whose size fits in memory."""
    from mvbench.baseline.config import check_number
    from mvbench.errors import UsageError
    if not isinstance(d, dict):
        raise UsageError(f"pillar grid must be a mapping, got {d!r}")
    pairs = {k: d.get(k, [0.0, 2.0] if k == "z_range" else None) for k in ("origin", "shape", "z_range")}
    for k, v in pairs.items():
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise UsageError(f"pillar grid {k} must be two numbers, got {v!r}")
    for v in (*pairs["origin"], *pairs["z_range"]):
        check_number("pillar grid origin / z range", v, -1e6, 1e6)
    check_number("pillar size", d.get("cell"), 0.01, 100)
    nx, ny = (check_number("pillar grid shape", n, 1, 10**5, integer=True) for n in pairs["shape"])
    if nx * ny > 10**7:
        raise UsageError(f"pillar grid of {nx} x {ny} cells is too large")


def load_weights(module, state, path, what: str = "network") -> None:
    """``module.load_state_dict(state)``; weights of another shape or config are a DataError."""
    try:
        module.load_state_dict(state)
    except (RuntimeError, KeyError, TypeError, AttributeError) as e:
        lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()] or [type(e).__name__]
        first = lines[1] if len(lines) > 1 else lines[0]
        raise DataError(f"the {what} weights do not fit the checkpoint's config ({first})", path,
                        hint="the checkpoint was edited or written by another version") from None


def load_regressor(ckpt: dict, path):
    """The checkpoint's standing-point regressor; a damaged one is a DataError naming the file."""
    from mvbench.views.standing import StandingRegressor
    try:
        return StandingRegressor.from_state(ckpt["standing"])
    except (RuntimeError, KeyError, TypeError, ValueError, AttributeError) as e:
        raise DataError(f"the checkpoint's standing-point regressor is damaged ({type(e).__name__})", path) from None


#: check_rig's hint where a trained model meets another rig
OTHER_RIG_HINT = "a model trained on one folder predicts on that rig; train on a collection for a model of any rig"


def rig_difference(ckpt: dict, ds) -> str | None:
    """What differs between ``ds``'s rig and a one-folder checkpoint's training rig (its ground
    grid, its camera count), in words; None when it is the same rig (a camera subset of it
    included) or the checkpoint is a collection's."""
    try:
        check_rig(ckpt, ds)
    except Exception as e:                  # noqa: BLE001 - check_rig's UsageError: its detail is the difference
        return getattr(e, "detail", str(e))
    return None


def check_rig(ckpt: dict, ds, hint: str | None = None) -> None:
    """UsageError unless ``ds`` has the ground grid and camera count the checkpoint was trained on
    (the rig's count: a camera subset of the rig passes; which subset, mvbench.baseline.cameras);
    a collection's checkpoint is rig-agnostic: any grid and camera count."""
    from mvbench.errors import UsageError
    if ckpt.get("sequences") is not None:
        return
    if ds.grid.to_dict() != ckpt["grid"]:
        raise UsageError(f"dataset grid {ds.grid.to_dict()['shape']} differs from the checkpoint's "
                         f"{ckpt['grid'].get('shape')}", ds.root, hint=hint)
    rec = ckpt.get("cameras")
    subset = isinstance(rec, dict) and "of" in rec and len(rec.get("numbers") or ()) == int(ckpt["n_views"])
    rig = int(rec["of"]) if subset else int(ckpt["n_views"])
    have = len(getattr(ds, "rig_names", ds.cameras))
    if have != rig:
        raise UsageError(f"dataset has {have} cameras, the checkpoint was trained on a rig of {rig}", ds.root, hint=hint)


def sequences_of(ckpt: dict, path) -> list[dict] | None:
    """A collection run's sequence records (name, root, fit, val frames, ...); None for a run on
    one folder. A damaged list is a DataError naming the file."""
    seqs = ckpt.get("sequences")
    if seqs is None:
        return None

    def frames(v):
        return isinstance(v, list) and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
    if not isinstance(seqs, list) or not seqs or not all(
            isinstance(s, dict) and isinstance(s.get("name"), str) and isinstance(s.get("root"), str)
            and frames(s.get("fit")) and frames(s.get("val")) for s in seqs):
        raise DataError("checkpoint's sequences are damaged (each needs name, root, fit and val frames)", path)
    return seqs


def frames_of(ckpt: dict, key: str, path) -> list[int]:
    """The frame list ``ckpt[key]`` (fit_frames / val_frames) of a resumable checkpoint."""
    f = ckpt.get(key)
    if not isinstance(f, (list, tuple)) or not f or not all(isinstance(x, int) and not isinstance(x, bool) for x in f):
        raise DataError(f"checkpoint's {key} are missing or damaged", path)
    return list(f)


def detected_nothing(val) -> bool:
    """True when a run's validation record says the model detected nothing at any threshold.

    ``val`` is a checkpoint's ``val`` / ``best`` dict (or a log line's): ``max_detections`` (the
    most detections at any validation threshold) when recorded; in older runs, MODA 0 with recall
    0 (no match and no false positive at the chosen threshold) counts as nothing detected.
    """
    if not isinstance(val, dict):
        return False
    n = val.get("max_detections")
    if n is not None:
        return int(n) == 0
    return val.get("N_pred") == 0 or (val.get("MODA") == 0 and val.get("recall") == 0)


def blind_model_message(val, epochs=None, fit_frames=None) -> str:
    """The warning for a model that never detected anything on validation, with the likely cause."""
    thr = val.get("threshold") if isinstance(val, dict) else None
    size = []
    if fit_frames is not None:
        size.append(f"{fit_frames} training frame(s)")
    if epochs is not None:
        size.append(f"{epochs} epoch(s)")
    return ("the model detected nothing on the validation frames at any threshold"
            + (f" (the 'best' threshold {thr:g} was kept only because every threshold gave MODA 0)"
               if thr is not None else "")
            + "; likely cause: too little training" + (f" ({', '.join(size)})" if size else "")
            + " for the heatmap to rise above the lowest threshold; train on more frames (--max-frames) "
              "or for more epochs, or check the boxes / standing points it is fed")
