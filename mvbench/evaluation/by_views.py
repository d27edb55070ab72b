"""``mvbench eval --by-views``: recall by how many cameras see each person, precision by how
many cameras cover each prediction.

GT side: each annotated person of a scored frame falls in the bucket of the number of the
listed cameras (``--cameras``, default all) that have a box of it in the annotations (0 only
with ``--cameras``: people seen only by other cameras); its ``tp`` counts the people matched by
strict matching (a match to an *ignored* person, ``--gt-visible-in``, counts: the bucket says
``ignored``), ``recall = tp / n_gt``. Prediction side: each counted prediction falls in the
bucket of the number of listed cameras whose image holds its ground point (the calibration's
projection, :func:`mvbench.views.visibility.views_seeing`); ``precision = pred_tp / n_pred`` with
``pred_tp`` the predictions matched to a counted person (predictions matched to ignored people
are left out of both). Intervals: the per-frame bucket counts resampled with the same draws as
the run's frame bootstrap (so they are paired across methods too).
"""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError


def views_tables(G, res, pdf, mask, mask_mode: str) -> dict:
    """The per-frame bucket counts of one method: {'frames': its scored frames, 'n_gt', 'tp',
    'n_pred', 'pred_tp': (n_frames, N + 1) arrays} (N: the listed cameras)."""
    from mvbench.views.visibility import ground_points, views_seeing

    if G.views is None:
        raise UsageError("--by-views needs the per-view boxes of a dataset's annotations")
    frames = np.asarray(res.frames, np.int64)
    gf = np.asarray(G.df["frame"], np.int64)
    gsel = np.isin(gf, frames)
    gxy = np.column_stack([np.asarray(G.df["x"], float), np.asarray(G.df["y"], float)])
    pf = np.asarray(pdf["frame"], np.int64)
    pxy = np.column_stack([np.asarray(pdf["x"], float), np.asarray(pdf["y"], float)])
    psel = np.isin(pf, frames)
    if mask is not None:
        if mask_mode == "both":
            gsel &= mask.contains(gxy)
        psel &= mask.contains(pxy)
    matched_gt = np.zeros(gf.size, bool)
    matched_gt[res.match_arrays["gt"]] = True
    ign_gt, ign_pred = res.ignored_matches if res.ignored_matches is not None else (np.zeros(0, int),) * 2
    matched_gt[ign_gt] = True
    pred_tp = np.zeros(pf.size, bool)
    pred_tp[res.match_arrays["pred"]] = True
    psel[ign_pred] = False                      # matched to an ignored person: counts neither way
    cover = views_seeing(G.cameras, ground_points(pxy[psel])) if psel.any() else np.zeros(0, np.int64)
    fi_g = np.searchsorted(frames, gf[gsel])
    fi_p = np.searchsorted(frames, pf[psel])
    nb = len(G.cameras) + 1
    return {"frames": frames,
            "n_gt": _per_frame(fi_g, G.views[gsel], None, frames.size, nb),
            "tp": _per_frame(fi_g, G.views[gsel], matched_gt[gsel], frames.size, nb),
            "n_pred": _per_frame(fi_p, cover, None, frames.size, nb),
            "pred_tp": _per_frame(fi_p, cover, pred_tp[psel], frames.size, nb)}


#: the bucket tables, in the order their columns are resampled
TABLES = ("n_gt", "tp", "n_pred", "pred_tp")


def entries(tables: dict, gt_visible_in) -> list[dict]:
    """One entry per camera count 0..N from a method's bucket tables (see the module docstring)."""
    tot = {k: tables[k].sum(axis=0) for k in TABLES}
    out = []
    for v in range(tot["n_gt"].size):
        n, tp, npr, ptp = (int(tot[k][v]) for k in TABLES)
        out.append({"views": v, "n_gt": n, "tp": tp, "fn": n - tp, "recall": 100.0 * tp / n if n else None,
                    "n_pred": npr, "pred_tp": ptp, "fp": npr - ptp, "precision": 100.0 * ptp / npr if npr else None,
                    "ignored": bool(gt_visible_in is not None and v < gt_visible_in)})
    return out


def stacked_columns(tables: dict, frames: np.ndarray) -> np.ndarray:
    """The bucket tables side by side (n_gt | tp | n_pred | pred_tp) on the frame list ``frames``
    (zero rows where the method scored no such frame): extra columns of the paired bootstrap."""
    nb = tables["n_gt"].shape[1]
    out = np.zeros((frames.size, 4 * nb))
    rows = np.searchsorted(frames, tables["frames"])
    for j, k in enumerate(TABLES):
        out[rows, j * nb:(j + 1) * nb] = tables[k]
    return out


def add_cis(entries_: list[dict], totals: np.ndarray, level: float) -> None:
    """Percentile intervals of each bucket's recall and precision from resampled totals
    (n_boot, 4 (N + 1)) in :func:`stacked_columns`' order."""
    from mvbench.evaluation.statistics import percentile_ci

    nb = len(entries_)
    t = {k: totals[:, j * nb:(j + 1) * nb] for j, k in enumerate(TABLES)}
    with np.errstate(invalid="ignore", divide="ignore"):
        rec = np.where(t["n_gt"] > 0, 100.0 * t["tp"] / np.maximum(t["n_gt"], 1), np.nan)
        pre = np.where(t["n_pred"] > 0, 100.0 * t["pred_tp"] / np.maximum(t["n_pred"], 1), np.nan)
    for v, e in enumerate(entries_):
        e["recall_ci"] = percentile_ci(rec[:, v], level)
        e["precision_ci"] = percentile_ci(pre[:, v], level)


def _per_frame(fi: np.ndarray, bucket: np.ndarray, weight, n_frames: int, nb: int) -> np.ndarray:
    """(n_frames, nb) counts of rows by (frame index, bucket), ``weight`` a bool per row or None."""
    idx = fi.astype(np.int64) * nb + np.clip(np.asarray(bucket, np.int64), 0, nb - 1)
    w = None if weight is None else np.asarray(weight, np.float64)
    return np.bincount(idx, weights=w, minlength=n_frames * nb).reshape(n_frames, nb)


def table_lines(report) -> list[str]:
    """Terminal lines: per method, recall by cameras seeing the person and precision by coverage."""
    from mvbench.evaluation.report import _f

    lines = []
    for m in report.ranked():
        if not m.by_views:
            continue
        cams = report.gt_info.get("cameras") or []
        lines.append(f"by views ({m.name}; cameras {', '.join(cams)}): recall % (GT) by cameras that see the "
                     "person, precision % (predictions) by cameras that cover the prediction")
        for key, n, lbl in (("recall", "n_gt", "  recall   "), ("precision", "n_pred", "  precision")):
            cells = [f"{e['views']}: {_f(e[key])} ({e[n]}){'*' if key == 'recall' and e['ignored'] else ''}"
                     for e in m.by_views if e[n]]
            lines.append(lbl + "  " + "   ".join(cells))
        if any(e["ignored"] and e["n_gt"] for e in m.by_views):
            lines.append("  * ignored people (--gt-visible-in): neither counted nor missed")
    return lines


def plot_views(report, path, force: bool = False):
    """A bar chart of recall by the number of cameras that see each person, one bar per method."""
    from mvbench.extras import figure_png, pyplot
    from mvbench.fileio import write_bytes

    plt = pyplot()
    methods = [m for m in report.ranked() if m.by_views]
    fig, ax = plt.subplots(figsize=(7, 4))
    nb = len(methods[0].by_views) if methods else 0
    width = 0.8 / max(1, len(methods))
    for i, m in enumerate(methods):
        xs = np.arange(nb) + (i - (len(methods) - 1) / 2) * width
        ys = [e["recall"] if e["recall"] is not None else 0.0 for e in m.by_views]
        bars = ax.bar(xs, ys, width, label=m.name)
        for b, e in zip(bars, m.by_views):
            if e.get("recall_ci") and e["recall_ci"][0] is not None:
                lo, hi = e["recall_ci"]
                ax.plot([b.get_x() + b.get_width() / 2] * 2, [lo, hi], color="black", linewidth=1)
    ax.set_xticks(np.arange(nb))
    ax.set_xlabel("cameras that see the person")
    ax.set_ylabel("recall (%)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return write_bytes(path, figure_png(fig), force=force)
