"""Threshold-free scores of scored detections: AP on the ground plane and the threshold curve.

Inputs are numpy arrays in metres: GT ``frame, xy`` and predictions ``frame, xy, score``.
Definitions (docs/scored.md):

- **AP** (percent): the predictions of the scored frames by descending score (ties: file
  order); each in turn matches the nearest still-unmatched GT of its frame within the radius
  (ties in distance: the GT that comes first); precision and recall after each prediction;
  AP = mean over the 101 recall levels 0, 0.01, ..., 1 of the highest precision at recall >=
  that level (0 where none). Recall levels are compared exactly (100 TP >= k N, integers).
  ``mAP`` averages AP over :data:`MAP_RADII`.
- **Threshold curve**: MODA, MODP, precision, recall of the predictions with score >= t, with
  strict mode's optimal matching, at every distinct score t (descending).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.frameset import distinct, member, union
from mvbench.evaluation.matching.strict import RADIUS_TOL, candidate_pairs
from mvbench.evaluation.metrics import METRICS, clear_mod
from mvbench.evaluation.scored.matching import greedy_tp, position_in_group, score_order, threshold_deltas
# block_weights/CHUNK: the frame draws of paired_bootstrap, reused so that AP and MODA resamples agree
from mvbench.evaluation.statistics import CHUNK, block_weights, percentile_ci

#: Radii (metres) over which mAP averages AP.
MAP_RADII = (0.25, 0.5, 1.0)
#: The recall levels of AP, as integers k for recall k / 100.
RECALL_LEVELS = np.arange(101)
#: How the best MODA on the scored frames is labelled wherever it is reported.
ORACLE_LABEL = "oracle — chosen on the scored frames, not a result"


@dataclass
class ScoredInput:
    """Validated inputs: GT and predictions restricted to the scored frames, frame indices into ``frames``."""

    frames: np.ndarray
    gt_fi: np.ndarray
    gt_xy: np.ndarray
    pr_fi: np.ndarray
    pr_xy: np.ndarray
    score: np.ndarray
    notes: list[str]

    @property
    def n_gt_per_frame(self) -> np.ndarray:
        return np.bincount(self.gt_fi, minlength=self.frames.size)

    @cached_property
    def order(self) -> np.ndarray:
        """Predictions by descending score, ties in file order."""
        return score_order(self.score)

    @cached_property
    def rank(self) -> np.ndarray:
        """Each prediction's position in :attr:`order`."""
        rank = np.empty(self.order.size, np.int64)
        rank[self.order] = np.arange(self.order.size)
        return rank

    @cached_property
    def frame_rank(self) -> np.ndarray:
        """Each prediction's position in score order among the predictions of its frame."""
        return position_in_group(self.pr_fi, self.rank, self.frames.size, self.order)


def _xy(xy, n: int, what: str) -> np.ndarray:
    a = np.asarray(xy, np.float64).reshape(-1, 2) if np.size(xy) else np.zeros((0, 2))
    if a.shape[0] != n:
        raise UsageError(f"{what}: {a.shape[0]} points for {n} frame numbers")
    if not np.isfinite(a).all():
        raise UsageError(f"{what} has NaN or infinite coordinates")
    return a


def prepare(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, frames=None,
            extra_frames: str = "error") -> ScoredInput:
    """Check the arrays and keep the scored frames (default: every frame of GT or predictions).

    GT outside ``frames`` is left out; predictions outside raise UsageError, or are dropped
    with a note when ``extra_frames='drop'`` (as in strict ``evaluate``).
    """
    if extra_frames not in ("error", "drop"):
        raise UsageError(f"extra_frames must be 'error' or 'drop', got {extra_frames!r}")
    gf = np.asarray(gt_frame).astype(np.int64, copy=False).reshape(-1)
    pf = np.asarray(pred_frame).astype(np.int64, copy=False).reshape(-1)
    gxy = _xy(gt_xy, gf.size, "gt")
    pxy = _xy(pred_xy, pf.size, "predictions")
    sc = np.asarray(pred_score, np.float64).reshape(-1)
    if sc.size != pf.size:
        raise UsageError(f"predictions: {sc.size} scores for {pf.size} points")
    if not np.isfinite(sc).all():
        raise UsageError("predictions have NaN or infinite scores", hint="every score must be a finite number")
    fr = union(gf, pf) if frames is None else distinct(np.asarray(list(frames), np.int64))
    notes = []
    gfi, pfi = np.searchsorted(fr, gf), np.searchsorted(fr, pf)
    g_in, p_in = member(fr, gf, gfi), member(fr, pf, pfi)
    if not p_in.all():
        extra = distinct(pf[~p_in])
        msg = f"{int((~p_in).sum())} prediction(s) in {extra.size} frame(s) outside the scored frames"
        if extra_frames == "error":
            raise UsageError(msg + f" (first: {int(extra[0])})", hint="pass the frames they belong to, or drop them")
        notes.append(msg + " (dropped)")
    if not g_in.all():
        gfi, gxy = gfi[g_in], gxy[g_in]
    if not p_in.all():
        pfi, pxy, sc = pfi[p_in], pxy[p_in], sc[p_in]
    return ScoredInput(fr, gfi, gxy, pfi, pxy, sc, notes)


def check_radius(radius: float) -> float:
    """``radius`` as a float, or UsageError unless a positive number of metres."""
    r = float(radius)
    if not (np.isfinite(r) and r > 0):
        raise UsageError(f"radius must be a positive number of metres, got {radius!r}")
    return r


# ---- AP ------------------------------------------------------------------------------------
@dataclass
class APResult:
    """AP (percent, NaN without GT) and what the bootstrap needs: each prediction in score
    order with its frame index and greedy TP flag, and the GT count per frame."""

    AP: float
    radius: float
    pred_fi: np.ndarray
    pred_tp: np.ndarray
    n_gt_per_frame: np.ndarray

    @property
    def counts(self) -> dict[str, int]:
        tp = int(self.pred_tp.sum())
        return {"TP": tp, "FP": int(self.pred_tp.size - tp), "N_gt": int(self.n_gt_per_frame.sum()),
                "N_pred": int(self.pred_tp.size)}


def ap_from_flags(tp_flags: np.ndarray, n_gt: int) -> float:
    """Interpolated AP (percent) of predictions already in score order, from their TP flags."""
    tp_at = np.flatnonzero(tp_flags)
    ctp = np.arange(1, tp_at.size + 1)
    return float(_interpolated_ap(ctp[None, :], (tp_at + 1)[None, :], np.array([n_gt]))[0])


def _interpolated_ap(ctp: np.ndarray, cnt: np.ndarray, n_gt: np.ndarray) -> np.ndarray:
    """Row-wise AP (percent) from the PR points after each true positive: ``ctp``, ``cnt`` (R, n)
    cumulative TP and prediction counts there, ``n_gt`` (R,); rows with N = 0 give NaN.

    Points after a false positive never matter: the point before has the same recall and a
    higher precision. For level k the first point with 100 TP >= k N (exact integers); the
    envelope (max precision from there on) is the highest precision at any recall >= the level.
    """
    R, n = ctp.shape
    out = np.full(R, np.nan)
    if n == 0:
        out[n_gt > 0] = 0.0
        return out
    env = np.maximum.accumulate((ctp / np.maximum(cnt, 1))[:, ::-1], axis=1)[:, ::-1]
    for i in np.flatnonzero(n_gt > 0).tolist():
        first = np.searchsorted(100 * ctp[i], RECALL_LEVELS * int(n_gt[i]), side="left")
        out[i] = 100.0 * np.where(first < n, env[i, np.minimum(first, n - 1)], 0.0).mean()
    return out


def average_precision(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, radius: float = 0.5,
                      frames=None, extra_frames: str = "error") -> APResult:
    """AP on the ground plane at ``radius`` metres (module doc); ``frames`` as in :func:`prepare`."""
    inp = prepare(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, frames, extra_frames)
    return ap_of(inp, check_radius(radius))


def ap_of(inp: ScoredInput, radius: float, pairs=None) -> APResult:
    """AP of prepared inputs; ``pairs``: the candidate (gi, pj, d) at ``radius``, if already known."""
    order, rank = inp.order, inp.rank
    gi, pj, d = pairs if pairs is not None else candidate_pairs(inp.gt_fi, inp.gt_xy, inp.pr_fi, inp.pr_xy, radius)
    tp = greedy_tp(gi, pj, d, rank, inp.frame_rank)[order]
    n_gt = inp.n_gt_per_frame
    return APResult(ap_from_flags(tp, int(n_gt.sum())), radius, inp.pr_fi[order], tp, n_gt)


def mean_ap(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, radii=MAP_RADII, frames=None,
            extra_frames: str = "error") -> dict[str, float]:
    """AP at each radius (keys ``AP@<r>``) and their mean ``mAP`` (percent; NaN without GT)."""
    inp = prepare(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, frames, extra_frames)
    pairs = pairs_by_radius(inp, [check_radius(r) for r in radii])
    out = {f"AP@{r:g}": ap_of(inp, r, p).AP for r, p in pairs.items()}
    out["mAP"] = float(np.mean(list(out.values()))) if out else float("nan")
    return out


def pairs_by_radius(inp: ScoredInput, radii) -> dict[float, tuple]:
    """Candidate pairs at each radius, from one query at the largest (the same sets as one query each)."""
    radii = [float(r) for r in radii]
    if not radii:
        return {}
    pairs = candidate_pairs(inp.gt_fi, inp.gt_xy, inp.pr_fi, inp.pr_xy, max(radii))
    found = {}
    for r in sorted(set(radii), reverse=True):    # each from the last (larger) one's: fewer to filter
        keep = np.flatnonzero(pairs[2] <= r + RADIUS_TOL)
        if keep.size < pairs[2].size:
            pairs = tuple(a[keep] for a in pairs)
        found[r] = pairs
    return {r: found[r] for r in radii}           # in the order given (mean_ap averages them so)


def ap_bootstrap_ci(ap: APResult, n_boot: int = 1000, seed: int = 0, level: float = 95.0,
                    block: int = 1) -> list[float | None]:
    """Percentile CI of AP over frame resamples: the same resampled frames as the MODA CIs of
    ``statistics.paired_bootstrap`` with the same seed and block (so AP and MODA pair up)."""
    n_frames = ap.n_gt_per_frame.size
    if n_boot <= 0 or n_frames == 0:
        return [None, None]
    return percentile_ci(np.concatenate(list(_resampled_aps(ap, n_boot, seed, block))), level)


def _resampled_aps(ap: APResult, n_boot: int, seed: int, block: int):
    """AP resamples chunk by chunk, drawing frames exactly as ``paired_bootstrap`` does."""
    rng = np.random.default_rng(seed)
    for lo in range(0, n_boot, CHUNK):
        yield ap_resamples(ap, block_weights(rng, ap.n_gt_per_frame.size, min(CHUNK, n_boot - lo), block))


def ap_resamples(ap: APResult, weights: np.ndarray) -> np.ndarray:
    """AP (percent) of each resample; ``weights`` (n_boot, n_frames): how often each frame is drawn.

    A resample repeats each frame w times; its greedy matching is the original one repeated.
    Its predictions are ordered by score, ties in the original file order with the copies of
    a prediction side by side; the point after a prediction's last copy dominates the points
    between its copies, so weighted cumulative sums give each resample's AP exactly.
    """
    n_frames = ap.n_gt_per_frame.size
    per_frame = np.bincount(ap.pred_fi, minlength=n_frames)
    if per_frame.size and int(per_frame.max()) * n_frames >= 1 << 32:
        raise UsageError("too many predictions for the AP bootstrap (more than 2**32 in a resample)")
    samples = np.empty(weights.shape[0])
    tp_at = np.flatnonzero(ap.pred_tp)
    # one cumulative sum gives both counts: TP copies in the high 32 bits, all copies in the low
    unit = np.where(ap.pred_tp, (1 << 32) + 1, 1).astype(np.int64)
    for b in range(weights.shape[0]):       # one resample at a time: cache-sized arrays are fastest
        w = np.asarray(weights[b], np.int64)
        packed = np.cumsum(w[ap.pred_fi] * unit)[tp_at]
        samples[b] = _interpolated_ap((packed >> 32)[None], (packed & 0xFFFFFFFF)[None],
                                      np.array([w @ ap.n_gt_per_frame]))[0]
    return samples


# ---- threshold curve -----------------------------------------------------------------------
@dataclass
class ThresholdCurve:
    """Strict scores of the predictions with score >= ``threshold[i]``; thresholds descending.

    Arrays of one entry per distinct score: ``n_pred``, ``TP``, ``sim`` (summed 1 - d/radius
    over the matches) and the metrics in percent (strict rules: NaN where undefined).
    ``notes``: what the input preparation left out (e.g. dropped predictions).
    """

    radius: float
    N_gt: int
    threshold: np.ndarray
    n_pred: np.ndarray
    TP: np.ndarray
    sim: np.ndarray
    notes: list[str] = field(default_factory=list)

    @property
    def FP(self) -> np.ndarray:
        return self.n_pred - self.TP

    @property
    def FN(self) -> np.ndarray:
        return self.N_gt - self.TP

    def metrics(self) -> dict[str, np.ndarray]:
        return clear_mod(self.TP, self.FP, self.FN, self.N_gt, self.sim, "strict")

    def point(self, i: int | None) -> dict:
        """Counts and metrics at curve index ``i`` (None: above every score, no predictions kept)."""
        if i is None:
            tp, n, sim, t = 0, 0, 0.0, None
        else:
            tp, n, sim, t = int(self.TP[i]), int(self.n_pred[i]), float(self.sim[i]), float(self.threshold[i])
        m = clear_mod(tp, n - tp, self.N_gt - tp, self.N_gt, sim, "strict")
        return {"threshold": t, **{k: float(m[k]) for k in METRICS},
                "TP": tp, "FP": n - tp, "FN": self.N_gt - tp, "N_gt": self.N_gt, "N_pred": n}

    def at(self, t: float) -> dict:
        """Counts and metrics when the predictions with score >= ``t`` are kept."""
        k = int(np.searchsorted(-self.threshold, -float(t), side="right"))   # thresholds >= t
        return {**self.point(k - 1 if k else None), "threshold": float(t)}

    def to_dict(self) -> dict:
        """JSON-ready columns (NaN and infinities as None)."""
        cols = {"threshold": self.threshold, "N_pred": self.n_pred, "TP": self.TP, "FP": self.FP,
                "FN": self.FN, **self.metrics()}
        return {"radius": self.radius, "N_gt": self.N_gt,
                **{k: [_num(x) for x in np.asarray(v).tolist()] for k, v in cols.items()}}


def _num(x):
    return x if isinstance(x, int) or np.isfinite(x) else None


def threshold_curve(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, radius: float = 0.5,
                    frames=None, extra_frames: str = "error") -> ThresholdCurve:
    """Strict MODA, MODP, precision, recall at every distinct score (module doc), matched
    incrementally: each prediction's change of TP and similarity, then one cumulative sum."""
    inp = prepare(gt_frame, gt_xy, pred_frame, pred_xy, pred_score, frames, extra_frames)
    return curve_of(inp, check_radius(radius))


def curve_of(inp: ScoredInput, radius: float, pairs=None) -> ThresholdCurve:
    """Threshold curve of prepared inputs; ``pairs`` as in :func:`ap_of`."""
    order, rank = inp.order, inp.rank
    gi, pj, d = pairs if pairs is not None else candidate_pairs(inp.gt_fi, inp.gt_xy, inp.pr_fi, inp.pr_xy, radius)
    sim = np.clip(1.0 - d / radius, 0.0, 1.0)
    dtp, dsim = threshold_deltas(gi, pj, d, sim, rank, inp.score.size)
    s = inp.score[order]
    last = np.flatnonzero(np.r_[s[1:] != s[:-1], True]) if s.size else np.zeros(0, np.int64)
    return ThresholdCurve(radius, int(inp.gt_fi.size), s[last], last + 1,
                          np.cumsum(dtp[order])[last], np.cumsum(dsim[order])[last], list(inp.notes))


# ---- choosing a threshold --------------------------------------------------------------------
def _best_index(curve: ThresholdCurve) -> int | None:
    """Index of the best MODA (fewest FN + FP, exact integers); ties: the higher threshold."""
    if curve.threshold.size == 0:
        return None
    return int(np.argmin(curve.FN + curve.FP))            # argmin keeps the first: highest threshold


def oracle_threshold(curve: ThresholdCurve) -> dict:
    """The best MODA on the scored frames and its threshold, labelled as an oracle (not a result)."""
    return {"label": ORACLE_LABEL, **curve.point(_best_index(curve))}


def choose_threshold(val_curve: ThresholdCurve) -> float | None:
    """The threshold with the best validation MODA (ties: the higher one); None without predictions."""
    i = _best_index(val_curve)
    return None if i is None else float(val_curve.threshold[i])
