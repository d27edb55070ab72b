"""Standing points for the annotator: the box bottom centre, or the baseline's learned model."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from mvbench.errors import UsageError
from mvbench.fileio import check_readable
from mvbench.views import standing as _views_standing
from mvbench.views.detections2d import BOX

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from mvbench.datasets import Dataset

StandingPointFn = Callable[["Dataset", int, "pd.DataFrame"], np.ndarray]


def bottom_centre(ds, frame, dets) -> np.ndarray:
    """Standing points (n, 2) px: the centre of each box's bottom edge."""
    return _views_standing.bottom_centre(dets[list(BOX)].to_numpy(np.float64))


def standing_point_fn(spec: str) -> StandingPointFn:
    """'bottom' -> :func:`bottom_centre`; 'model:<ckpt>' -> the learned standing-point regressor
    (:class:`mvbench.views.standing.StandingRegressor`) read from a checkpoint: a baseline run's
    ``model.pt`` (its ``standing`` entry) or a saved regressor state. Needs torch."""
    if spec in (None, "bottom"):
        return bottom_centre
    if not str(spec).startswith("model:"):
        raise UsageError(f"unknown standing point {spec!r}", hint="use bottom or model:<ckpt>")
    ckpt = spec[len("model:"):]
    if not ckpt:
        raise UsageError("--standing-point model: needs a checkpoint path", hint="model:RUN/model.pt")
    if not Path(ckpt).exists() and not Path(ckpt).is_symlink():
        raise UsageError("standing-point checkpoint not found", ckpt)
    check_readable(ckpt, "standing-point checkpoint")
    reg = _load_regressor(ckpt)

    def learned(ds, frame, dets) -> np.ndarray:
        if reg.n_views and reg.n_views != ds.n_views:      # 0: a collection's regressor, any rig
            raise UsageError(f"the standing-point model was trained on {reg.n_views} views, the dataset has "
                             f"{ds.n_views}", ckpt)
        return reg.predict(dets[list(BOX)].to_numpy(np.float64), dets["view"].to_numpy(), ds.cameras)

    learned.is_point_model = True
    return learned


def _load_regressor(ckpt: str):
    try:
        import torch
    except ImportError as e:
        raise UsageError(f"learned standing points need torch ({e})",
                         hint="install the 'baseline' extra or use --standing-point bottom")
    try:
        state = torch.load(ckpt, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for a bad or foreign file
        raise UsageError(f"cannot read the checkpoint ({type(e).__name__}: {str(e)[:120]})", ckpt)
    if isinstance(state, dict) and isinstance(state.get("standing"), dict):
        state = state["standing"]
    if not (isinstance(state, dict) and {"net", "mean", "std", "n_views"} <= set(state)):
        raise UsageError("checkpoint holds no standing-point regressor", ckpt,
                         hint="train the baseline with --standing-point learned")
    return _views_standing.StandingRegressor.from_state(state)
