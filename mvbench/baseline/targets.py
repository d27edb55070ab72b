"""Training targets and loss: Gaussian occupancy maps on the pillar grid, CenterNet focal loss.

:func:`gaussian_targets` (numpy): every person's pillar gets 1, its neighbours
exp(-d² / 2σ²) (σ = √2 cells, 17 x 17 window), overlapping people combine by max.
:func:`focal_loss` (torch): CenterNet's penalty-reduced focal loss, α = 2, β = 4:
positives (target == 1) -(1 - p)^α log p, negatives -(1 - t)^β p^α log(1 - p), normalised by
the number of positives ('centernet') or each part by its own count ('mvchm', as the authors'
code does).
"""
from __future__ import annotations

import numpy as np

from .pillars import PillarGrid


def gaussian_kernel(size: int = 17, sigma: float = 2 ** 0.5) -> np.ndarray:
    """(size, size) float32 Gaussian with peak 1 at the centre (size odd)."""
    r = np.arange(size) - size // 2
    return np.exp(-(r[:, None] ** 2 + r[None, :] ** 2) / (2 * sigma ** 2)).astype(np.float32)


def gaussian_targets(xy, pgrid: PillarGrid, sigma: float = 2 ** 0.5, size: int = 17) -> np.ndarray:
    """Target map (nx, ny) float32 for people at world xy (n, 2) metres; people outside the
    pillar grid are ignored."""
    nx, ny = pgrid.shape
    out = np.zeros((nx, ny), np.float32)
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if not len(xy):
        return out
    gx, gy = pgrid.cell_of(xy)
    k = gaussian_kernel(size, sigma)
    r = size // 2
    for x, y in zip(gx.tolist(), gy.tolist()):
        if not (0 <= x < nx and 0 <= y < ny):
            continue
        x0, x1, y0, y1 = max(0, x - r), min(nx, x + r + 1), max(0, y - r), min(ny, y + r + 1)
        np.maximum(out[x0:x1, y0:y1], k[x0 - x + r:x1 - x + r, y0 - y + r:y1 - y + r], out=out[x0:x1, y0:y1])
    return out


def focal_loss(logits, target, alpha: float = 2.0, beta: float = 4.0, normalise: str = "centernet"):
    """Penalty-reduced focal loss between logits (B, nx, ny) and Gaussian targets (same shape)."""
    import torch
    import torch.nn.functional as F

    logp = F.logsigmoid(logits)
    log1mp = F.logsigmoid(-logits)
    p = torch.sigmoid(logits)
    pos = target >= 1.0 - 1e-6
    pos_loss = -(((1 - p) ** alpha) * logp)[pos].sum()
    neg_w = (1 - target) ** beta
    neg_loss = -((p ** alpha) * log1mp * neg_w)[~pos].sum()
    n_pos = pos.sum().clamp(min=1)
    if normalise == "centernet":
        return (pos_loss + neg_loss) / n_pos
    if normalise == "mvchm":
        return pos_loss / n_pos + neg_loss / (~pos).sum().clamp(min=1)
    raise ValueError(f"unknown normalisation {normalise!r}")
