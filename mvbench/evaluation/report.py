"""Rendering an :class:`~mvbench.evaluation.run.EvalReport`: terminal table, JSON, CSV, per-frame CSV.

Metrics are in percent, as the field reports them, printed to one decimal.
"""
from __future__ import annotations

import csv
import io
import math

from mvbench.evaluation.metrics import METRICS, metric_table


def _f(v, fmt: str = ".1f") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-inf" if isinstance(v, float) and v == -math.inf else "n/a"
    return format(v, fmt)


def table(report) -> str:
    """One row per method, sorted by MODA (best first), with bootstrap CIs when computed."""
    s = report.settings
    have_ci = bool(s.get("bootstrap"))
    shown = [k for k in metric_table("detection") if k.table]
    rows = []
    for m in report.ranked():
        r = m.result
        cells = []
        for k in shown:
            v = _f(r.metrics[k.name], k.fmt)
            if have_ci and m.ci.get(k.name):
                lo, hi = m.ci[k.name]
                v += f" [{_f(lo, k.fmt)}, {_f(hi, k.fmt)}]"
            cells.append(v)
        c = r.counts
        rows.append([m.name] + cells + [str(c["TP"]), str(c["FP"]), str(c["FN"]), str(c["N_gt"]), str(r.n_frames)])
    ci_lbl = f" [{s['ci']:g}% CI]" if have_ci else ""
    head = (["method"] + [k.title + (ci_lbl if i == 0 else "") for i, k in enumerate(shown)]
            + ["TP", "FP", "FN", "GT", "frames"])
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    lines = [_row(head, widths), _row(["-" * w for w in widths], widths)]
    lines += [_row(r, widths) for r in rows]
    gt = report.gt_info
    where = gt.get("path") or gt.get("root") or gt.get("dataset")
    mask = f"; mask {s['mask']} ({s['mask_mode']})" if s.get("mask") else ""
    lines.insert(0, f"mvbench eval: {s['compat']} mode, radius {s['radius']:g} m, GT {where}"
                    f" ({gt.get('split')}){mask}")
    if have_ci:
        lines.append(f"CIs: frame bootstrap, {s['bootstrap']} resamples, seed {s['seed']}"
                     + (f", blocks of {s['block']} frames" if s.get("block", 1) > 1 else ""))
    if report.comparisons:
        lines.append("paired bootstrap, P(MODA of A > MODA of B):")
        for c in report.comparisons:
            p = c["p_a_better"]
            lines.append(f"  {c['a']} > {c['b']}: {'n/a' if p is None else f'{p:.3f}'}")
    for m in report.ranked():
        for n in m.result.notes:
            lines.append(f"note ({m.name}): {n}")
        if m.sweep:
            lines.append(f"sweep ({m.name}): " + "  ".join(f"{row['radius']:g} m: {_f(row['MODA'])}" for row in m.sweep))
    from mvbench.evaluation.scored.run import table_lines
    lines += table_lines(report)
    return "\n".join(lines)


def _row(cells, widths) -> str:
    out = [cells[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(cells[1:], widths[1:])]
    return "  ".join(out).rstrip()


def csv_text(report) -> str:
    """One row per method: metrics, CI bounds, counts, file and hash."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    head = ["rank", "method"] + list(METRICS) + [f"{k}_ci_{b}" for k in METRICS for b in ("lo", "hi")] + \
        ["TP", "FP", "FN", "N_gt", "N_pred", "frames", "compat", "radius", "file", "sha256"]
    w.writerow(head)
    s = report.settings
    for i, m in enumerate(report.ranked(), 1):
        r = m.result
        ci = [m.ci.get(k, [None, None])[j] for k in METRICS for j in (0, 1)]
        w.writerow([i, m.name] + [_c(r.metrics[k]) for k in METRICS] + [_c(v) for v in ci]
                   + [r.counts[k] for k in ("TP", "FP", "FN", "N_gt", "N_pred")]
                   + [r.n_frames, s["compat"], s["radius"], m.file, m.sha256])
    return buf.getvalue()


def _c(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return repr(float(v))


def per_frame_csv(report) -> str:
    """One row per (method, frame): counts and the frame's own MODA (percent, empty if no GT)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["method", "frame", "n_gt", "n_pred", "tp", "fp", "fn", "ignored", "moda", "sum_1_minus_d_over_r"])
    for m in report.ranked():
        fc = m.result.frame_counts
        cols = [fc[k].tolist() for k in ("frame", "n_gt", "n_pred", "tp", "fp", "fn", "ignored", "sim")]
        for frame, n_gt, n_pred, tp, fp, fn, ign, sim in zip(*cols):
            moda = "" if n_gt == 0 else repr(100.0 * (1 - (fn + fp) / n_gt))
            w.writerow([m.name, frame, n_gt, n_pred, tp, fp, fn, ign, moda, repr(float(sim))])
    return buf.getvalue()


def json_document(report) -> dict:
    """The ``--json`` document (see docs/eval.md for its schema)."""
    return report.document()
