"""Tracking statistics: moving-block bootstrap over frames, confidence intervals and paired
comparisons of several methods on the same resampled frames.

A resample is a weight per evaluated frame (how many times it was drawn). Blocks of ``block``
consecutive frames are drawn (default :data:`DEFAULT_BLOCK`, see docs/tracking.md for how it
was chosen) so that identities survive inside a block. ``circular=False`` draws them with the
detection bootstrap's own helper (:func:`mvbench.evaluation.statistics.block_weights`, the same
draws as ``mvbench eval`` for a seed); the default ``circular=True`` lets a block wrap from the
last frame to the first, so that every frame has expected weight 1: a plain moving block draws
the first and last frames ``block`` times less often, and a tracker's start-up errors sit in the
first frames (on MVDet's Wildtrack tracks the moving-block MOTA interval lies almost wholly
above the point estimate). Wrapping costs nothing here: CLEAR events stay charged to their
frames and IDF1/HOTA ignore frame order.

What a resample's metric is:

- CLEAR MOT (MOTA, MOTP, precision, recall) and MODA/MODP: the per-frame events of the whole
  evaluation (matches, misses, switches, false positives, distances), summed with the weights.
  An identity switch stays charged to the frame where it happened in the video.
- IDF1/IDP/IDR and HOTA/DetA/AssA/LocA are not sums of per-frame counts (a global id assignment,
  a global alignment): they are recomputed on the resampled frame multiset (every sum over
  frames weighted), which is exactly the metric of a sequence holding each frame ``w`` times.
  HOTA's per-frame matching depends on the global alignment; ``hota='exact'`` (default)
  re-solves it per resample; ``hota='fixed'`` keeps the full evaluation's matches, an
  approximation measured against exact recomputation on Wildtrack (docs/tracking.md: HOTA
  interval ends within 0.4 points, DetA's up to 2 points) and only about 2x faster.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.frameset import distinct
from mvbench.evaluation.metrics import MetricNames, resampled_tracking_metrics
from mvbench.evaluation.statistics import CHUNK, block_weights, p_better, percentile_ci

#: Annotated frames per block (5 s of Wildtrack): 96-97 % of Wildtrack's GT rows lie on tracks at
#: least this long (``python tools/studies/track_block.py``), so most identities cross no block edge.
DEFAULT_BLOCK = 10
#: Metrics that get an interval (ratios and MOTP_m; the counts IDSW, Frag, MT/PT/ML get none).
CI_KEYS = MetricNames("tracking", "ci")
#: Metrics recomputed per resample (a global id assignment, HOTA's global association): their
#: resamples lean above the point estimate, so their intervals are shifted back by the lean
#: (:func:`shifted_ci`; docs/tracking.md, "Intervals").
SHIFTED_KEYS = MetricNames("tracking", "shifted")
#: Metrics that are weighted sums of the per-frame table (the other interval metrics are recomputed)
SUMMED_KEYS = MetricNames("tracking", "summed")
#: How the intervals are made, as recorded in a report's ``bootstrap.interval``.
INTERVAL = "percentile; " + ", ".join(SHIFTED_KEYS) + " shifted by the resamples' lean"
#: Metrics compared pairwise: P(A > B) over the paired resamples.
COMPARE_KEYS = MetricNames("tracking", "compared")
#: Columns of the per-frame table (counts of the whole evaluation, frame by frame).
FRAME_COLUMNS = ("frame", "gt", "pred", "matches", "switches", "misses", "false_positives", "dist_sum",
                 "det_tp", "det_sim", "idtp")


@dataclass
class Prepared:
    """One method's evaluation, kept for resampling: the frame data, the full score, the
    per-frame table (``FRAME_COLUMNS``) and HOTA's unweighted matches."""

    fd: object
    score: object
    radius: float
    table: dict
    hota_matches: tuple
    id_pairs: tuple


def prepare_method(gt, pred, radius: float, frames, score=None) -> Prepared:
    """Score ``pred`` on ``frames`` (or take its ``score``, already computed) and keep what the
    resamples need."""
    from mvbench.evaluation.matching.strict import max_matching_min_cost
    from mvbench.tracking.clear import clear_events, per_frame_counts
    from mvbench.tracking.hota import matches
    from mvbench.tracking.metrics import id_pairs, identity, prepare, score_tracks
    from mvbench.tracking.tracks import track_table

    gt, pred = track_table(gt), track_table(pred)
    score = score_tracks(gt, pred, radius, frames) if score is None else score
    fd = prepare(gt, pred, score.radius, frames)
    n = fd.frames.size
    table = per_frame_counts(fd, clear_events(fd))
    m = max_matching_min_cost(fd.gi, fd.pj, fd.d)
    table["det_tp"] = np.bincount(fd.g_fi[m.gt], minlength=n)
    table["det_sim"] = np.bincount(fd.g_fi[m.gt], weights=1.0 - m.dist / score.radius, minlength=n)
    pairs = id_pairs(fd)
    table["idtp"] = identity(fd, per_frame=True, pairs=pairs)
    return Prepared(fd, score, score.radius, table, matches(fd, score.radius), pairs)


def frame_sums(p: Prepared, w: np.ndarray) -> dict[str, np.ndarray]:
    """The per-frame table's columns summed with the weights of every resample (rows of ``w``)."""
    return {k: np.asarray(w, np.float64) @ np.asarray(p.table[k], np.float64) for k in FRAME_COLUMNS[1:]}


def metrics_of_sums(t: dict, radius: float) -> dict[str, np.ndarray]:
    """CLEAR MOT and MODA/MODP (``SUMMED_KEYS``) from weighted per-frame sums (:func:`frame_sums`,
    or their totals over a collection's drawn sequences)."""
    counts = {"num_objects": t["gt"], "num_predictions": t["pred"], "num_misses": t["misses"],
              "num_switches": t["switches"], "num_false_positives": t["false_positives"],
              "num_detections": t["matches"] + t["switches"], "dist_sum": t["dist_sum"], "radius": radius,
              "det_TP": t["det_tp"], "det_FP": t["pred"] - t["det_tp"], "det_FN": t["gt"] - t["det_tp"],
              "det_sim": t["det_sim"]}
    return resampled_tracking_metrics(counts, SUMMED_KEYS)


def summed_metrics(p: Prepared, w: np.ndarray) -> dict[str, np.ndarray]:
    """CLEAR MOT and MODA/MODP of every resample (rows of ``w``): weighted per-frame sums."""
    return metrics_of_sums(frame_sums(p, w), p.radius)


def recomputed_metrics(p: Prepared, w: np.ndarray, exact_hota: bool = True) -> dict[str, float]:
    """IDF1/IDP/IDR and HOTA/DetA/AssA/LocA of one resample (frame weights ``w``), recomputed on
    the resampled frame multiset."""
    from mvbench.tracking.hota import hota
    from mvbench.tracking.metrics import identity

    w = np.asarray(w, np.float64)
    n_gt, n_pr = float(w @ p.table["gt"]), float(w @ p.table["pred"])
    idtp = identity(p.fd, weights=w, pairs=p.id_pairs)["IDTP"]
    h = hota(p.fd, p.radius, weights=w, fixed=None if exact_hota else p.hota_matches)
    counts = {"IDTP": idtp, "num_objects": n_gt, "num_predictions": n_pr,
              **{"hota_" + k: h[k] for k in ("HOTA", "DetA", "AssA", "LocA")}}
    return {k: float(v) for k, v in resampled_tracking_metrics(counts, SHIFTED_KEYS).items()}


def circular_weights(rng, n_frames: int, k: int, block: int) -> np.ndarray:
    """(k, n_frames) circular-block draw counts: ``ceil(n / block)`` blocks starting anywhere,
    wrapping past the last frame, cut to ``n_frames`` draws; every frame's expected count is 1."""
    if n_frames == 0:
        return np.zeros((k, 0))
    block = max(1, min(int(block), n_frames))
    starts = rng.integers(0, n_frames, size=(k, -(-n_frames // block)))
    idx = ((starts[:, :, None] + np.arange(block)[None, None, :]) % n_frames).reshape(k, -1)[:, :n_frames]
    idx = idx + (np.arange(k) * n_frames)[:, None]
    return np.bincount(idx.ravel(), minlength=k * n_frames).reshape(k, n_frames).astype(np.float64)


def resample(preps: list[Prepared], n_boot: int, seed: int = 0, block: int = DEFAULT_BLOCK,
             hota: str = "exact", circular: bool = True) -> tuple[list[dict[str, np.ndarray]], str]:
    """Per-resample metrics (``CI_KEYS``) of every method on the same resampled frames, and the
    HOTA mode used ('exact' or 'fixed'). All ``preps`` must share one frame list."""
    if hota not in ("exact", "fixed"):
        raise UsageError(f"hota must be 'exact' or 'fixed', not {hota!r}")
    if not preps:
        return [], hota
    n_frames = preps[0].fd.frames.size
    if any(not np.array_equal(q.fd.frames, preps[0].fd.frames) for q in preps):
        raise UsageError("paired resampling needs every method scored on the same frames")
    mode = hota
    out = [{k: np.zeros(n_boot) for k in CI_KEYS} for _ in preps]
    rng = np.random.default_rng(seed)
    for lo in range(0, n_boot, CHUNK):
        k = min(CHUNK, n_boot - lo)
        w = (circular_weights if circular else block_weights)(rng, n_frames, k, block)
        for q, o in zip(preps, out):
            s = summed_metrics(q, w)
            for key in SUMMED_KEYS:
                o[key][lo:lo + k] = s[key]
            for r in range(k):
                for key, v in recomputed_metrics(q, w[r], mode == "exact").items():
                    o[key][lo + r] = v
    return out, mode


def shifted_ci(samples, point, level: float = 95.0) -> list[float | None]:
    """The percentile interval of ``samples`` moved by their lean, mean(samples) - ``point``, and
    kept inside [0, 100]: re-fitting the id assignment (IDF1) and the global association (HOTA)
    to each resample makes resamples score higher than the sequence itself; the lean estimates
    by how much (the bootstrap's own bias estimate). On simulated clips with a known expected
    value this brought the 95 % intervals' coverage from 0.73-0.87 to 0.91-0.96 where blocks
    are many enough (``python tools/studies/track_ci_coverage.py``). Plain percentile when ``point`` is
    undefined."""
    lo, hi = percentile_ci(samples, level)
    if lo is None or point is None or not np.isfinite(point):
        return [lo, hi]
    lean = float(np.nanmean(samples)) - float(point)
    return [float(np.clip(lo - lean, 0.0, 100.0)), float(np.clip(hi - lean, 0.0, 100.0))]


def _json_number(v):
    v = float(v)
    return None if np.isnan(v) else v


def _check(bootstrap, block, ci, seed) -> tuple[int, int, float, int]:
    from mvbench.bounds import MAX_TRACK_BOOTSTRAP, check_block, check_number, check_resamples, check_seed
    return (check_resamples(bootstrap, "bootstrap", MAX_TRACK_BOOTSTRAP), check_block(block, "block"),
            check_number("ci", ci, 0, 100, lo_ok=False, hi_ok=False), check_seed(seed, "seed"))


#: A resample needs at least this many blocks: with one block covering every frame each circular
#: resample is the sequence itself and every interval collapses to the point estimate.
MIN_BLOCKS = 4


def effective_block(block: int, n_frames: int) -> int:
    """``block``, shortened so that ``n_frames`` hold at least :data:`MIN_BLOCKS` blocks (the 40
    Wildtrack test frames keep the default 10; a 10-frame sequence gets blocks of 2)."""
    return max(1, min(int(block), int(n_frames) // MIN_BLOCKS))


def track_report(gt_tracks, preds: dict, radius: float = 1.0, bootstrap: int = 1000, seed: int = 0,
                 block: int = DEFAULT_BLOCK, ci: float = 95.0, frames=None, hota: str = "exact",
                 circular: bool = True) -> dict:
    """Metrics, confidence intervals, paired comparisons and the per-frame table of several
    track tables ``preds`` ({name: tracks}) against ``gt_tracks``, in the stable JSON shape of
    docs/tracking.md (Statistics). ``frames``: the evaluated frames (default: every frame with GT
    or any method's prediction, the same for all methods so that resamples are paired)."""
    bootstrap, block, ci, seed = _check(bootstrap, block, ci, seed)
    from mvbench.tracking.tracks import track_table

    gt_tracks = track_table(gt_tracks)
    preds = {str(k): track_table(v) for k, v in preds.items()}
    if frames is None:
        frames = distinct(np.concatenate([np.asarray(gt_tracks["frame"], np.int64)]
                                          + [np.asarray(v["frame"], np.int64) for v in preds.values()]))
    frames = distinct(np.asarray(frames, np.int64))
    preps = [prepare_method(gt_tracks, v, radius, frames) for v in preds.values()]
    block = effective_block(block, frames.size)
    samples, mode = resample(preps, bootstrap, seed, block, hota, circular) if bootstrap else ([], None)
    methods = {}
    for i, (name, p) in enumerate(zip(preds, preps)):
        ci_d = {k: (shifted_ci(samples[i][k], p.score.metrics.get(k), ci) if k in SHIFTED_KEYS
                    else percentile_ci(samples[i][k], ci)) for k in CI_KEYS} if samples else {}
        methods[name] = {"metrics": p.score.metrics, "counts": p.score.counts, "ci": ci_d,
                         "per_frame": [{c: (int(v) if c not in ("dist_sum", "det_sim") else float(v))
                                        for c, v in zip(FRAME_COLUMNS, row)}
                                       for row in zip(*(p.table[c] for c in FRAME_COLUMNS))]}
    comparisons = []
    if samples:
        ranked = sorted(range(len(preps)), key=lambda i: (-np.nan_to_num(preps[i].score.metrics["HOTA"], nan=-1e300),
                                                           list(preds)[i]))
        names = list(preds)
        for x, a in enumerate(ranked):
            for b in ranked[x + 1:]:
                comparisons.append({"a": names[a], "b": names[b],
                                    "p_a_better": {k: p_better(samples[a][k], samples[b][k]) for k in COMPARE_KEYS}})
    return {"radius": float(preps[0].radius) if preps else float(radius),
            "frames": [int(f) for f in np.asarray(frames)],
            "bootstrap": {"resamples": bootstrap, "seed": seed, "block": block, "ci": ci, "hota": mode,
                          "circular": bool(circular), "interval": INTERVAL if bootstrap else None},
            "methods": methods, "comparisons": comparisons}
