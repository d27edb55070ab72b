"""A reference BEV tracker: constant-velocity Kalman filter in metres, gated Hungarian association,
simple birth and death rules; deterministic (same detections, same tracks).

Time comes from the frame numbers and the video frame rate (a dataset kind's ``frame_rate``):
Wildtrack numbers frames of its 10 fps video and annotates every 5th (0.5 s apart), MultiviewX
numbers its 2 fps frames 0, 1, ...
The x and y axes share one motion model, so each track's covariance is one 2 x 2 (position,
velocity) matrix applied to both axes; every step is vectorised over the live tracks.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.frameset import distinct
from mvbench.tracking.clear import assign_gated

#: Extra cost (metres) of matching a detection to a track not yet confirmed.
YOUNG_COST = 0.3


@dataclass(frozen=True)
class TrackerParams:
    """Tracker settings (metres, seconds)."""

    fps: float
    gate: float = 1.0            # max distance predicted position -> detection, metres
    min_hits: int = 2            # matched frames before a track is reported (its history included)
    max_missed: int = 2          # frames a track survives unmatched
    score_threshold: float | None = None
    sigma_acc: float = 0.5       # white-acceleration noise, m/s^2
    sigma_meas: float = 0.25     # detection noise, m
    sigma_vel0: float = 1.5      # velocity uncertainty of a new track, m/s


_FIELDS = ("px", "py", "vx", "vy", "pp", "pv", "vv", "hits", "missed", "key")


class _Live:
    """The live tracks as parallel arrays (struct of arrays: cheap per-frame numpy work)."""

    def __init__(self):
        for k in _FIELDS:
            setattr(self, k, np.zeros(0, np.int64 if k in ("hits", "missed", "key") else np.float64))

    @property
    def n(self) -> int:
        return int(self.key.size)

    def keep(self, m: np.ndarray) -> None:
        for k in _FIELDS:
            setattr(self, k, getattr(self, k)[m])

    def add(self, z: np.ndarray, key0: int, p: TrackerParams) -> None:
        k = z.shape[0]
        vals = {"px": z[:, 0], "py": z[:, 1], "vx": np.zeros(k), "vy": np.zeros(k),
                "pp": np.full(k, p.sigma_meas ** 2), "pv": np.zeros(k), "vv": np.full(k, p.sigma_vel0 ** 2),
                "hits": np.ones(k, np.int64), "missed": np.zeros(k, np.int64), "key": key0 + np.arange(k)}
        for f in _FIELDS:
            setattr(self, f, np.concatenate([getattr(self, f), vals[f]]))


def _predict(lv: _Live, dt: float, p: TrackerParams) -> None:
    if dt == 0 or lv.n == 0:
        return
    q = p.sigma_acc ** 2
    lv.px += dt * lv.vx
    lv.py += dt * lv.vy
    lv.pp += 2 * dt * lv.pv + dt * dt * lv.vv + q * dt ** 4 / 4
    lv.pv += dt * lv.vv + q * dt ** 3 / 2
    lv.vv += q * dt * dt


def _update(lv: _Live, r: np.ndarray, z: np.ndarray, p: TrackerParams) -> None:
    pp, pv = lv.pp[r], lv.pv[r]
    s = pp + p.sigma_meas ** 2
    kp, kv = pp / s, pv / s
    ix, iy = z[:, 0] - lv.px[r], z[:, 1] - lv.py[r]
    lv.px[r] += kp * ix
    lv.py[r] += kp * iy
    lv.vx[r] += kv * ix
    lv.vy[r] += kv * iy
    lv.pp[r] = (1 - kp) * pp
    lv.pv[r] = (1 - kp) * pv
    lv.vv[r] -= kv * pv


def _associate(lv: _Live, z: np.ndarray, p: TrackerParams) -> tuple[np.ndarray, np.ndarray]:
    """One gated Hungarian solve on distance; a young (unconfirmed) track pays ``YOUNG_COST``
    metres extra, so it takes a detection from a confirmed track only when clearly closer. The
    gate widens with the predicted position's uncertainty, up to twice its base value."""
    if lv.n == 0 or z.shape[0] == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    dx = lv.px[:, None] - z[None, :, 0]
    dy = lv.py[:, None] - z[None, :, 1]
    d = np.sqrt(dx * dx + dy * dy)
    gate = np.minimum(p.gate + np.sqrt(np.maximum(lv.pp - p.sigma_meas ** 2, 0.0)), 2 * p.gate)
    cost = d + YOUNG_COST * (lv.hits < p.min_hits)[:, None]
    cost[d > gate[:, None]] = np.nan
    return assign_gated(cost)


def _step(lv: _Live, out: list, frame: int, z: np.ndarray, sc: np.ndarray, dt: float,
          p: TrackerParams, next_key: int) -> int:
    """One frame: predict, associate, update, births, deaths; appends the frame's rows (matched
    or newborn tracks) to ``out``. Returns the next birth number."""
    _predict(lv, dt, p)
    r, c = _associate(lv, z, p)
    _update(lv, r, z[c], p)
    lv.hits[r] += 1
    lv.missed += 1
    lv.missed[r] = 0
    taken = np.zeros(z.shape[0], bool)
    taken[c] = True
    new = np.flatnonzero(~taken)
    if new.size:
        lv.add(z[new], next_key, p)
    rows = np.concatenate([r, lv.n - new.size + np.arange(new.size)]) if new.size else r
    out.append((np.full(rows.size, frame), lv.key[rows], lv.px[rows], lv.py[rows],
                np.concatenate([sc[c], sc[new]]), lv.hits[rows]))
    dead = lv.missed > p.max_missed
    if dead.any():
        lv.keep(~dead)
    return next_key + int(new.size)


#: The frame rates the tracker takes (video frames per second): time steps stay finite in the filter.
FPS_RANGE = (1e-3, 1e4)


def _params(fps, gate, min_hits, max_missed, score_threshold) -> TrackerParams:
    try:
        fps = float(fps)
        gate = float(gate)
        thr = None if score_threshold is None else float(score_threshold)
    except (TypeError, ValueError):
        raise UsageError(f"fps, gate and score_threshold must be numbers (got {fps!r}, {gate!r}, "
                         f"{score_threshold!r})") from None
    lo, hi = FPS_RANGE
    if not (np.isfinite(fps) and lo <= fps <= hi):
        raise UsageError(f"fps must be a number of video frames per second from {lo:g} to {hi:g}, not {fps!r}",
                         hint="Wildtrack 10, MultiviewX 2")
    if not (np.isfinite(gate) and gate > 0):
        raise UsageError(f"gate must be a positive distance in metres, not {gate!r}")
    if thr is not None and not np.isfinite(thr):
        raise UsageError(f"score_threshold must be a finite number, not {score_threshold!r}",
                         hint="leave it out to keep every detection")
    try:
        whole = all(not isinstance(v, bool) and float(v).is_integer() for v in (min_hits, max_missed))
    except (TypeError, ValueError):
        whole = False
    if not whole or int(min_hits) < 1 or int(max_missed) < 0:
        raise UsageError(f"min_hits must be an integer >= 1 and max_missed an integer >= 0 "
                         f"(got {min_hits!r}, {max_missed!r})")
    return TrackerParams(fps, gate, int(min_hits), int(max_missed), thr)


def track(detections, fps: float, gate: float = 1.0, min_hits: int = 2, max_missed: int = 2,
          score_threshold: float | None = None):
    """Tracks (DataFrame frame, id, x, y, score; metres) from a detection table (frame, x, y
    [, score]). ``fps``: video frames per second of the frame numbers (Wildtrack 10, MultiviewX 2);
    the time step between two frames is their difference / fps. A track dies after
    ``max_missed`` processed frames (frames with any detection) without a match.
    """
    p = _params(fps, gate, min_hits, max_missed, score_threshold)
    cols = list(getattr(detections, "columns", ()))
    missing = [c for c in ("frame", "x", "y") if c not in cols]
    if missing:
        raise UsageError(f"detections lack column(s) {', '.join(missing)}", hint="need frame, x, y (metres) [, score]")
    f = np.asarray(detections["frame"], np.int64)
    xy = np.stack([np.asarray(detections["x"], np.float64), np.asarray(detections["y"], np.float64)], -1)
    has_score = "score" in getattr(detections, "columns", ())
    sc = np.asarray(detections["score"], np.float64) if has_score else np.ones(f.size)
    if p.score_threshold is not None:
        if not has_score:
            raise UsageError("score_threshold needs detections with a score column")
        ok = sc >= p.score_threshold
        f, xy, sc = f[ok], xy[ok], sc[ok]
    order = np.lexsort((xy[:, 1], xy[:, 0], f))
    f, xy, sc = f[order], xy[order], sc[order]
    frames, start = np.unique(f, return_index=True)
    start = np.r_[start, f.size]
    lv, out, key, prev = _Live(), [], 0, None
    for k, fr in enumerate(frames.tolist()):
        dt = 0.0 if prev is None else (fr - prev) / p.fps
        a, b = start[k], start[k + 1]
        key = _step(lv, out, fr, xy[a:b], sc[a:b], dt, p, key)
        prev = fr
    return _result(out, p.min_hits, has_score)


def _result(out: list, min_hits: int, has_score: bool):
    """Rows of the tracks that reached ``min_hits`` (their first rows included), ids 1, 2, ...
    in birth order."""
    import pandas as pd

    cols = [np.concatenate(c) for c in zip(*out)] if out else [np.zeros(0)] * 6
    frame, key, x, y, score, hits = cols
    key = key.astype(np.int64)
    confirmed = distinct(key[hits >= min_hits])
    keep = np.isin(key, confirmed)
    ids = np.searchsorted(confirmed, key[keep]) + 1
    df = pd.DataFrame({"frame": frame[keep].astype(np.int64), "id": ids.astype(np.int64),
                       "x": x[keep], "y": y[keep], "score": score[keep]})
    df = df.sort_values(["frame", "id"], kind="stable").reset_index(drop=True)
    return df if has_score else df.drop(columns="score")
