"""Scoring BEV detections against ground truth: ``evaluate(gt, pred) -> EvalResult``.

Inputs are tables with columns ``frame, x, y`` in metres: pandas DataFrames at the API (a dict of
numpy column arrays, what the readers build inside ``mvbench eval``, works the same). Three modes:
'strict' (mvbench's definition, the default), 'pyeval' and 'matlab' (exact reproductions of
hou-yz/MVDet's Python evaluator and MATLAB devkit). See docs/eval.md for the differences.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.frameset import distinct, member, union
from mvbench.evaluation.metrics import COMPAT_MODES, METRICS, clear_mod, metric_table, undefined_note

__all__ = ["evaluate", "EvalResult", "sweep", "sweep_rows", "METRICS", "COMPAT_MODES"]

MASK_MODES = ("both", "pred-only", "ignore")


@dataclass
class EvalResult:
    """Outcome of one evaluation.

    ``metrics``: MODA, MODP, precision, recall in percent (NaN = undefined, strict mode only).
    ``counts``: TP, FP, FN, N_gt, N_pred over the scored frames. ``per_frame``: DataFrame with
    frame, n_gt, n_pred, tp, fp, fn, sim (sum of 1 - d/radius over the frame's matches),
    ignored (predictions that count neither way). ``matches``: DataFrame frame, gt, pred
    (row positions in the input tables), distance (metres). ``notes``: what a reference
    evaluator would have done differently (crashes, dropped rows). The same data as numpy
    arrays: ``frame_counts`` and ``match_arrays`` (no pandas needed).
    """

    compat: str
    radius: float
    metrics: dict[str, float]
    counts: dict[str, int]
    frame_counts: dict[str, np.ndarray]
    match_arrays: dict[str, np.ndarray]
    notes: list[str] = field(default_factory=list)
    mask_mode: str | None = None
    crashed: bool = False
    ignored_matches: tuple | None = None     # (gt rows, pred rows) matched to ignored people (gt_ignore)

    def __repr__(self) -> str:
        m = ", ".join(f"{k} {v:.1f}" for k, v in self.metrics.items())
        c = ", ".join(f"{k} {v}" for k, v in self.counts.items())
        return (f"EvalResult({self.compat}, radius {self.radius:g} m, {len(self.frame_counts.get('frame', []))} frames: "
                f"{m}; {c}" + (f"; {len(self.notes)} notes" if self.notes else "") + ")")

    @property
    def per_frame(self):
        import pandas as pd
        return pd.DataFrame(self.frame_counts)

    @property
    def matches(self):
        import pandas as pd
        return pd.DataFrame(self.match_arrays)

    @property
    def frames(self) -> np.ndarray:
        return self.frame_counts["frame"]

    @property
    def n_frames(self) -> int:
        return int(self.frame_counts["frame"].size)

    def counts_matrix(self) -> np.ndarray:
        """(n_frames, 5) float array of tp, fp, fn, n_gt, sim, for the bootstrap."""
        fc = self.frame_counts
        return np.column_stack([np.asarray(fc[c], np.float64) for c in ("tp", "fp", "fn", "n_gt", "sim")])

    def summary(self) -> str:
        m = self.metrics
        return (f"MODA {m['MODA']:.1f}  MODP {m['MODP']:.1f}  precision {m['precision']:.1f}  "
                f"recall {m['recall']:.1f}  (TP {self.counts['TP']}, FP {self.counts['FP']}, "
                f"FN {self.counts['FN']}, GT {self.counts['N_gt']}; {self.compat})")


def _xyf(df, what: str):
    cols = getattr(df, "columns", df if isinstance(df, dict) else None)
    if cols is None or not {"frame", "x", "y"} <= set(cols):
        raise UsageError(f"{what} must be a table with columns frame, x, y (metres)")
    f = np.asarray(df["frame"]).astype(np.int64, copy=False)
    x, y = np.asarray(df["x"], np.float64), np.asarray(df["y"], np.float64)
    xy = _pair_base(x, y)
    if xy is None:
        xy = np.column_stack([x, y])
    if xy.size and not np.isfinite(xy).all():
        raise UsageError(f"{what} has NaN or infinite coordinates")
    return f, xy


def _pair_base(x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """The (n, 2) array whose columns x and y are (what the readers build), else None."""
    b = x.base
    if (b is None or y.base is not b or not isinstance(b, np.ndarray) or b.dtype != np.float64 or b.ndim != 2
            or b.shape != (x.shape[0], 2) or not b.flags.c_contiguous):
        return None
    p = b.__array_interface__["data"][0]
    if x.__array_interface__["data"][0] != p or y.__array_interface__["data"][0] != p + 8:
        return None
    return b


def _to_cells(xy: np.ndarray, origin, cell: float) -> np.ndarray:
    c = (xy - np.asarray(origin, np.float64)) / cell
    r = np.rint(c)
    return np.where(np.abs(c - r) < 1e-6, r, c)


def evaluate(gt, pred, radius: float = 0.5, compat: str = "strict", mask=None,
             mask_mode: str = "both", frames: Sequence[int] | None = None,
             extra_frames: str = "error", grid=None, gt_ignore=None) -> EvalResult:
    """Score ``pred`` against ``gt`` (DataFrames with frame, x, y in metres).

    - ``radius`` (metres): match distance; in pyeval/matlab it becomes td = radius / 2.5 cm cells.
    - ``compat``: 'strict' | 'pyeval' | 'matlab'.
    - ``mask``: a :class:`mvbench.masks.maskfile.Mask`, a ``.mask.json`` path, or None, applied per ``mask_mode``: 'both' drops
      GT and predictions outside, 'pred-only' drops predictions outside, 'ignore' (strict
      only) makes GT outside don't-care (a prediction matched to it, or lying outside and
      unmatched, counts neither way; predictions outside may still match GT inside).
    - ``frames`` (strict): the frames to score; default all frames of gt and pred. GT in a
      scored frame without predictions is missed. Predictions in other frames raise
      UsageError, or are dropped with a note when ``extra_frames='drop'``. In pyeval/matlab the
      frames are those of the predictions, as in the originals; ``frames`` then only restricts
      both inputs.
    - ``grid``: used only by pyeval/matlab to express points in the field's 2.5 cm cells
      (default: cells from (0, 0)).
    - ``gt_ignore`` (strict): a bool per GT row, True = an *ignored* person (e.g. seen by too
      few of the test cameras, ``--gt-visible-in``). Predictions are matched against every GT
      row as usual; a prediction matched to an ignored person is neither TP nor FP (it counts
      in ``ignored``), an ignored person is never missed, unmatched predictions are FP.
    """
    if compat not in COMPAT_MODES:
        raise UsageError(f"unknown compat mode {compat!r}", hint="use strict, pyeval or matlab")
    if mask_mode not in MASK_MODES:
        raise UsageError(f"unknown mask mode {mask_mode!r}", hint="use both, pred-only or ignore")
    if not (np.isfinite(radius) and radius > 0):
        raise UsageError(f"radius must be a positive number of metres, got {radius!r}")
    if extra_frames not in ("error", "drop"):
        raise UsageError(f"extra_frames must be 'error' or 'drop', got {extra_frames!r}")
    if mask is not None and mask_mode == "ignore" and compat != "strict":
        raise UsageError("--mask-mode ignore is only defined for --compat strict",
                         hint="the reference evaluators know no don't-care regions; use both or pred-only")
    if isinstance(mask, (str, bytes)) or hasattr(mask, "__fspath__"):
        from mvbench.masks.maskfile import load_mask
        mask = load_mask(mask)
    gt_f, gt_xy = _xyf(gt, "gt")
    pr_f, pr_xy = _xyf(pred, "pred")
    if gt_ignore is not None:
        gt_ignore = np.asarray(gt_ignore, bool)
        if compat != "strict":
            raise UsageError("ignored ground truth (--gt-visible-in) is only defined for --compat strict",
                             hint="the reference evaluators have no ignored people")
        if gt_ignore.shape != gt_f.shape:
            raise UsageError(f"gt_ignore has {gt_ignore.size} values for {gt_f.size} GT rows")
        if not gt_ignore.any():
            gt_ignore = None
    if compat == "strict":
        return _evaluate_strict(gt_f, gt_xy, pr_f, pr_xy, radius, mask, mask_mode, frames, extra_frames, gt_ignore)
    return _evaluate_compat(gt_f, gt_xy, pr_f, pr_xy, radius, compat, mask, mask_mode, frames, grid)


def _evaluate_strict(gt_f, gt_xy, pr_f, pr_xy, radius, mask, mask_mode, frames, extra_frames, gt_ignore=None):
    from mvbench.evaluation.matching.strict import Matches, match_strict

    notes: list[str] = []
    if frames is None:
        fr = union(gt_f, pr_f)
    else:
        fr = distinct(np.asarray(list(frames), dtype=np.int64))
    gt_fi = np.searchsorted(fr, gt_f)            # frame index of every row (valid where selected)
    pr_fi = np.searchsorted(fr, pr_f)
    pr_sel = member(fr, pr_f, pr_fi)
    if not pr_sel.all():
        extra = distinct(pr_f[~pr_sel])
        msg = (f"{int((~pr_sel).sum())} prediction(s) in {extra.size} frame(s) outside the scored "
               f"frames: {shown_list(extra)}")
        if extra_frames == "error":
            raise UsageError(msg, hint=_frames_hint(extra, fr))
        notes.append(msg + " (dropped)")
    gt_sel = member(fr, gt_f, gt_fi)
    gt_care = np.ones(gt_f.shape, bool)
    pr_in = np.ones(pr_f.shape, bool)
    if mask is not None:
        g_in = mask.contains(gt_xy)
        pr_in = mask.contains(pr_xy)
        if mask_mode == "both":
            gt_sel &= g_in
            pr_sel &= pr_in
        elif mask_mode == "pred-only":
            pr_sel &= pr_in
        else:
            gt_care = g_in
    gsel = gt_sel & gt_care
    gi = None if gsel.all() else np.flatnonzero(gsel)         # None: every row (no index copies)
    pi = None if pr_sel.all() else np.flatnonzero(pr_sel)
    m = match_strict(*_rows(gt_fi, gt_xy, gi), *_rows(pr_fi, pr_xy, pi), radius)
    m = Matches(m.gt if gi is None else gi[m.gt], m.pred if pi is None else pi[m.pred], m.dist)
    counted = pr_sel.copy()
    if mask is not None and mask_mode == "ignore":
        matched = np.zeros(pr_f.shape, bool)
        matched[m.pred] = True
        cand = np.flatnonzero(pr_sel & ~matched & pr_in)
        gx = np.flatnonzero(gt_sel & ~gt_care)
        m2 = match_strict(gt_fi[gx], gt_xy[gx], pr_fi[cand], pr_xy[cand], radius)
        absorbed = cand[m2.pred]
        counted[absorbed] = False
        counted[pr_sel & ~matched & ~pr_in] = False
    ignored_matches = None
    if gt_ignore is not None:           # matched as usual; a match to an ignored person counts neither way
        to_ignored = gt_ignore[m.gt]
        counted[m.pred[to_ignored]] = False
        ignored_matches = (m.gt[to_ignored], m.pred[to_ignored])
        m = Matches(m.gt[~to_ignored], m.pred[~to_ignored], m.dist[~to_ignored])
        gsel = gsel & ~gt_ignore
        gi = np.flatnonzero(gsel)
    nf = fr.size
    n_gt = np.bincount(gt_fi if gi is None else gt_fi[gi], minlength=nf)
    n_pr = np.bincount(pr_fi[counted], minlength=nf)
    ign = np.bincount(pr_fi[pr_sel & ~counted], minlength=nf)
    mf = gt_fi[m.gt]
    tp = np.bincount(mf, minlength=nf)
    simv = np.clip(1.0 - m.dist / radius, 0.0, 1.0)
    sim = np.bincount(mf, weights=simv, minlength=nf)
    r = _result("strict", radius, fr, n_gt, n_pr, tp, sim, m.gt, m.pred, m.dist, gt_f, notes,
                mask_mode if mask is not None else None, ign)
    r.ignored_matches = ignored_matches
    return r


def _evaluate_compat(gt_f, gt_xy, pr_f, pr_xy, radius, compat, mask, mask_mode, frames, grid):
    from mvbench.evaluation.compat.reference import matlab_frames, pyeval_frames

    notes: list[str] = []
    gsel = np.ones(gt_f.shape, bool)
    psel = np.ones(pr_f.shape, bool)
    if frames is not None:
        fr = np.asarray(list(frames), dtype=np.int64)
        gsel &= np.isin(gt_f, fr)
        psel &= np.isin(pr_f, fr)
    if mask is not None:
        psel &= mask.contains(pr_xy)
        if mask_mode == "both":
            gsel &= mask.contains(gt_xy)
    gi = np.flatnonzero(gsel)
    pi = np.flatnonzero(psel)
    cell = grid.cell if grid is not None else 0.025
    origin = grid.origin if grid is not None else (0.0, 0.0)
    td = radius / cell
    gc = _to_cells(gt_xy[gi], origin, cell)
    pc = _to_cells(pr_xy[pi], origin, cell)
    if compat == "pyeval":
        cf = pyeval_frames(gt_f[gi], gc, pr_f[pi], pc, td, single_line=pi.size == 1,
                           gt_single_line=gi.size == 1)
    else:
        cf = matlab_frames(gt_f[gi], gc, pr_f[pi], pc, td)
    notes.extend(cf.notes)
    return _result(compat, radius, cf.frames, cf.n_gt, cf.n_pred, cf.tp, cf.sim, gi[cf.gt_idx],
                   pi[cf.pred_idx], cf.dist * cell, gt_f, notes,
                   mask_mode if mask is not None else None, None, crashed=cf.crashed)


def _result(compat, radius, fr, n_gt, n_pr, tp, sim, mg, mp, md, gt_f, notes, mask_mode, ign,
            crashed=False) -> EvalResult:
    n_gt = np.asarray(n_gt, np.int64)
    n_pr = np.asarray(n_pr, np.int64)
    tp = np.asarray(tp, np.int64)
    per_frame = {"frame": np.asarray(fr, np.int64), "n_gt": n_gt, "n_pred": n_pr, "tp": tp,
                 "fp": n_pr - tp, "fn": n_gt - tp, "sim": np.asarray(sim, np.float64),
                 "ignored": np.zeros(len(fr), np.int64) if ign is None else np.asarray(ign, np.int64)}
    TP, FP, FN, N = int(tp.sum()), int((n_pr - tp).sum()), int((n_gt - tp).sum()), int(n_gt.sum())
    vals = clear_mod(TP, FP, FN, N, float(np.sum(sim)), compat)
    metrics = {k: float(vals[k]) for k in METRICS}       # pyeval: empty/crash cases clamp to 0
    counts = {"TP": TP, "FP": FP, "FN": FN, "N_gt": N, "N_pred": int(n_pr.sum())}
    matches = {"frame": gt_f[mg] if len(mg) else np.zeros(0, np.int64),
               "gt": np.asarray(mg, np.int64), "pred": np.asarray(mp, np.int64),
               "distance": np.asarray(md, np.float64)}
    if metrics["MODA"] == -np.inf and compat != "matlab":
        notes.append("MODA is -inf: false positives but no GT (JSON null)")
    if compat == "strict":
        for m in metric_table("detection"):
            if np.isnan(metrics[m.name]):
                notes.append(undefined_note(m))
    return EvalResult(compat, radius, metrics, counts, per_frame, matches, notes, mask_mode, crashed)


def _rows(f: np.ndarray, xy: np.ndarray, idx: np.ndarray | None):
    """(f[idx], xy[idx]); ``idx`` None means every row (the usual case: no mask), without a copy."""
    if idx is None:
        return f, xy
    return f[idx], xy[idx]


def shown_list(a: np.ndarray, k: int = 8) -> str:
    a = a.tolist()
    return ", ".join(map(str, a[:k])) + (f", ... ({len(a)} in all)" if len(a) > k else "")


def _frames_hint(extra: np.ndarray, fr: np.ndarray) -> str:
    hints = []
    if fr.size and extra.max() < fr.size and extra.min() >= 0:
        hints.append("frames look like 0-based indices into the split: --frames split-index")
    if fr.size and np.isin(extra + fr.min(), fr).all():
        hints.append("frames look like offsets from the split's first frame: --frames split-offset")
    hints.append("--allow-extra-frames drops them with a warning")
    return "; ".join(hints)


def sweep_rows(gt, pred, radii: Sequence[float], **kwargs) -> list[dict]:
    """Metrics at several radii (metres): one dict per radius (radius, MODA, ..., TP, FP, FN)."""
    rows = []
    for r in radii:
        res = evaluate(gt, pred, radius=float(r), **kwargs)
        rows.append({"radius": float(r), **res.metrics, **{k: res.counts[k] for k in ("TP", "FP", "FN")}})
    return rows


def sweep(gt, pred, radii: Sequence[float], **kwargs):
    """Metrics at several radii (metres): DataFrame radius, MODA, MODP, precision, recall, TP, FP, FN."""
    import pandas as pd

    return pd.DataFrame(sweep_rows(gt, pred, radii, **kwargs))
