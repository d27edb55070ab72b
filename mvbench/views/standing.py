"""Standing points (the foot pixel of a box): bottom centre, oracle, or a small learned regressor.

- ``bottom``: the centre of the box's bottom edge.
- ``oracle``: the annotated ground position projected into the view (boxes without a known
  person, e.g. false boxes, fall back to the bottom centre).
- ``learned``: :class:`StandingRegressor`, a small MLP trained on the train split that predicts
  the foot as an offset from the bottom centre in units of the box height, from the box
  geometry in its view (normalised corners, aspect, size, which image borders it touches, the
  view). The paper uses a keypoint network on crops (MSPN); with no pretrained weights and,
  on Wildtrack, no images here, the geometry regressor is what can be trained from scratch.
"""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError

METHODS = ("bottom", "oracle", "learned")


def bottom_centre(boxes) -> np.ndarray:
    """(B, 2) pixels: the centre of each box's bottom edge."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    return np.stack([(b[:, 0] + b[:, 2]) / 2, b[:, 3]], axis=1)


def projected_truth(cameras, views, truth_xy) -> np.ndarray:
    """(B, 2) pixels: world ground points truth_xy (B, 2) projected in their views (NaN rows stay NaN)."""
    out = np.full((len(views), 2), np.nan)
    for v in np.unique(views):
        j = np.flatnonzero((views == v) & np.isfinite(truth_xy[:, 0]))
        if len(j):
            pts = np.c_[truth_xy[j], np.zeros(len(j))]
            out[j] = cameras[int(v)].project(pts)
    return out


def oracle_points(cameras, boxes, views, truth_xy) -> np.ndarray:
    """Projected truth where known, else the bottom centre."""
    sp = projected_truth(cameras, views, truth_xy)
    bad = ~np.isfinite(sp).all(axis=1)
    sp[bad] = bottom_centre(boxes)[bad]
    return sp


def box_features(boxes, views, cameras, view_identity: bool = True) -> np.ndarray:
    """(B, 9 + V) float32 geometry features of boxes in their views; (B, 9) without
    ``view_identity`` (no one-hot of the view: the same features on any rig)."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    views = np.asarray(views, dtype=np.int64)
    size = np.array([cameras[int(v)].image_size for v in views], np.float64).reshape(-1, 2)
    W, H = size[:, 0], size[:, 1]
    w = np.maximum(b[:, 2] - b[:, 0], 1.0)
    h = np.maximum(b[:, 3] - b[:, 1], 1.0)
    f = np.stack([b[:, 0] / W, b[:, 1] / H, b[:, 2] / W, b[:, 3] / H, np.log(w / h), np.log(h / H),
                  b[:, 0] <= 1, b[:, 2] >= W - 1, b[:, 3] >= H - 1], axis=1)
    if not view_identity:
        return f.astype(np.float32)
    onehot = np.eye(len(cameras))[views]
    return np.concatenate([f, onehot], axis=1).astype(np.float32)


class StandingRegressor:
    """MLP (features -> hidden -> hidden -> 2) predicting (du, dv) / box height from the bottom centre.

    ``n_views`` > 0: the features include the view's one-hot (one rig, that many cameras);
    ``n_views`` = 0: they do not, so one regressor serves any rig (trained on a collection's
    sequences with :meth:`fit_many`)."""

    def __init__(self, n_views: int, hidden: int = 64, state: dict | None = None):
        import torch
        from torch import nn
        self.n_views = n_views
        self.hidden = hidden
        n_in = 9 + int(n_views)
        self.net = nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                                 nn.ReLU(), nn.Linear(hidden, 2))
        self.mean = torch.zeros(n_in)
        self.std = torch.ones(n_in)
        if state is not None:
            self.net.load_state_dict(state["net"])
            self.mean, self.std = state["mean"], state["std"]
        self.report: dict = dict(state.get("report", {})) if state else {}

    def state(self) -> dict:
        return {"net": self.net.state_dict(), "mean": self.mean, "std": self.std,
                "n_views": self.n_views, "hidden": self.hidden, "report": self.report}

    @classmethod
    def from_state(cls, state: dict) -> "StandingRegressor":
        return cls(state["n_views"], state["hidden"], state)

    @staticmethod
    def targets(boxes, foot_px) -> np.ndarray:
        b = np.asarray(boxes, np.float64)
        h = np.maximum(b[:, 3] - b[:, 1], 1.0)
        bc = bottom_centre(b)
        return ((foot_px - bc) / h[:, None]).astype(np.float32)

    def fit(self, boxes, views, cameras, foot_px, steps: int = 1500, lr: float = 3e-3, seed: int = 0,
            val_fraction: float = 0.1) -> dict:
        """Train on boxes with known foot pixels; returns (and keeps) a report of pixel errors."""
        return self.fit_many([(boxes, views, cameras, foot_px)], steps, lr, seed, val_fraction)

    def fit_many(self, parts, steps: int = 1500, lr: float = 3e-3, seed: int = 0, val_fraction: float = 0.1) -> dict:
        """:meth:`fit` on the boxes of several rigs: ``parts`` = [(boxes, views, cameras, foot_px)],
        each part's features in its own cameras (``n_views`` 0 for more than one rig)."""
        import torch
        Xs, Bs, Fs = [], [], []
        for boxes, views, cameras, foot_px in parts:
            boxes, views, foot_px = np.asarray(boxes, np.float64).reshape(-1, 4), np.asarray(views), np.asarray(foot_px)
            ok = np.isfinite(foot_px).all(axis=1)
            Xs.append(box_features(boxes[ok], views[ok], cameras, self.n_views > 0))
            Bs.append(boxes[ok]); Fs.append(foot_px[ok])
        X, boxes, foot = np.concatenate(Xs), np.concatenate(Bs), np.concatenate(Fs)
        if len(X) < 20:
            raise UsageError(f"too few boxes with a known standing point ({len(X)}) to train the regressor")
        Y = self.targets(boxes, foot)
        rng = np.random.default_rng(seed)
        perm = rng.permutation(len(X))
        n_val = max(1, int(val_fraction * len(X)))
        va, tr = perm[:n_val], perm[n_val:]
        g = torch.Generator().manual_seed(seed)
        torch.manual_seed(seed)
        for m in self.net.modules():
            if hasattr(m, "reset_parameters"):
                m.reset_parameters()
        Xt, Yt = torch.from_numpy(X), torch.from_numpy(Y)
        self.mean = Xt[tr].mean(0)
        self.std = Xt[tr].std(0).clamp(min=1e-3)
        Xn = (Xt - self.mean) / self.std
        opt = torch.optim.Adam(self.net.parameters(), lr=lr)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, steps)
        bs = min(4096, len(tr))
        trt = torch.from_numpy(tr)
        self.net.train()
        for _ in range(steps):
            idx = trt[torch.randint(len(tr), (bs,), generator=g)]
            loss = torch.nn.functional.smooth_l1_loss(self.net(Xn[idx]), Yt[idx], beta=0.02)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
        self.net.eval()
        h = np.maximum(boxes[:, 3] - boxes[:, 1], 1.0)
        pred = self._predict(X[va], boxes[va])
        err = np.linalg.norm(pred - foot[va], axis=1)
        err_b = np.linalg.norm(bottom_centre(boxes[va]) - foot[va], axis=1)
        self.report = {"boxes": int(len(X)), "held_out": int(n_val),
                       "median_px": float(np.median(err)), "median_px_bottom": float(np.median(err_b)),
                       "median_frac_height": float(np.median(err / h[va])),
                       "median_frac_height_bottom": float(np.median(err_b / h[va]))}
        return self.report

    def _predict(self, X: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """(B, 2) standing-point pixels of boxes with features ``X``."""
        import torch
        with torch.no_grad():
            d = self.net((torch.from_numpy(X) - self.mean) / self.std).numpy().astype(np.float64)
        h = np.maximum(boxes[:, 3] - boxes[:, 1], 1.0)
        return bottom_centre(boxes) + d * h[:, None]

    def predict(self, boxes, views, cameras) -> np.ndarray:
        """(B, 2) standing-point pixels."""
        b = np.asarray(boxes, np.float64).reshape(-1, 4)
        if not len(b):
            return np.zeros((0, 2))
        return self._predict(box_features(b, views, cameras, self.n_views > 0), b)


def standing_points(method: str, cameras, fb, regressor: StandingRegressor | None = None) -> np.ndarray:
    """Standing points (B, 2) of a :class:`~mvbench.baseline.boxes.FrameBoxes` by ``method``."""
    if method == "bottom":
        return bottom_centre(fb.boxes)
    if method == "oracle":
        return oracle_points(cameras, fb.boxes, fb.views, fb.truth_xy)
    if method == "learned":
        if regressor is None:
            raise UsageError("standing point 'learned' needs a trained regressor (train with --standing-point learned)")
        return regressor.predict(fb.boxes, fb.views, cameras)
    raise UsageError(f"unknown standing-point method {method!r}", hint="use bottom, oracle or learned")
