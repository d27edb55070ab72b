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


def table(report, per_sequence: bool = False) -> str:
    """One row per method, sorted by MODA (best first), with bootstrap CIs when computed; on a
    collection the pooled figures, then the mean over sequences (and with ``per_sequence`` one
    row per method and sequence)."""
    s = report.settings
    have_ci = bool(s.get("bootstrap"))
    shown = [k for k in metric_table("detection") if k.table]
    rows = []
    for m in report.ranked():
        r = m.result
        cells = _cells(r.metrics, m.ci if have_ci else {}, shown)
        c = r.counts
        rows.append([m.name] + cells + [str(c["TP"]), str(c["FP"]), str(c["FN"]), str(c["N_gt"]), str(r.n_frames)])
    ci_lbl = f" [{s['ci']:g}% CI]" if have_ci else ""
    if s.get("collection"):
        rows = [[r[0] + " (pooled)"] + r[1:] for r in rows]
        rows += _collection_rows(report, shown, have_ci, per_sequence)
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
    if have_ci and s.get("collection"):
        lines.append(f"CIs: two-level bootstrap (sequences, then frames), {s['bootstrap']} resamples, seed {s['seed']}"
                     + (f", blocks of {s['block']} frames" if s.get("block", 1) > 1 else ""))
    elif have_ci:
        lines.append(f"CIs: frame bootstrap, {s['bootstrap']} resamples, seed {s['seed']}"
                     + (f", blocks of {s['block']} frames" if s.get("block", 1) > 1 else ""))
    if report.comparisons:
        lines.append("paired bootstrap, P(MODA of A > MODA of B):")
        for c in report.comparisons:
            p = c["p_a_better"]
            macro = ("" if "p_a_better_macro" not in c else
                     "  (mean over sequences: " + ("n/a" if c["p_a_better_macro"] is None
                                                   else f"{c['p_a_better_macro']:.3f}") + ")")
            lines.append(f"  {c['a']} > {c['b']}: {'n/a' if p is None else f'{p:.3f}'}{macro}")
    for m in report.ranked():
        for n in m.result.notes:
            lines.append(f"note ({m.name}): {n}")
        if m.sweep:
            lines.append(f"sweep ({m.name}): " + "  ".join(f"{row['radius']:g} m: {_f(row['MODA'])}" for row in m.sweep))
    from mvbench.evaluation.by_views import table_lines as views_lines
    from mvbench.evaluation.scored.run import table_lines
    lines += table_lines(report)
    lines += views_lines(report)
    return "\n".join(lines)


def _cells(metrics: dict, ci: dict, shown) -> list[str]:
    """The metric cells of a row: each value, with its interval when ``ci`` has one."""
    cells = []
    for k in shown:
        v = _f(metrics[k.name], k.fmt)
        if ci.get(k.name):
            lo, hi = ci[k.name]
            v += f" [{_f(lo, k.fmt)}, {_f(hi, k.fmt)}]"
        cells.append(v)
    return cells


def _collection_rows(report, shown, have_ci, per_sequence: bool) -> list[list[str]]:
    """Rows of a collection's table: each method's mean over sequences, then (``per_sequence``)
    its row per sequence."""
    rows = []
    for m in report.ranked():
        cells = _cells(m.macro, m.macro_ci if have_ci else {}, shown)
        rows.append([f"{m.name} (mean of {len(m.sequences)} sequences)"] + cells + [""] * 5)
    if per_sequence:
        for m in report.ranked():
            for q in m.sequences:
                c = q["counts"]
                rows.append([f"{m.name} {q['sequence']}"] + [_f(q["metrics"][k.name], k.fmt) for k in shown]
                            + [str(c["TP"]), str(c["FP"]), str(c["FN"]), str(c["N_gt"]), str(q["frames"])])
    return rows


def _row(cells, widths) -> str:
    out = [cells[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(cells[1:], widths[1:])]
    return "  ".join(out).rstrip()


def csv_text(report) -> str:
    """One row per method: metrics, CI bounds, counts, file and hash. On a collection a
    ``sequence`` column follows the method: its pooled row ('pooled'), its mean over sequences
    ('mean') and one row per sequence."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    coll = bool(report.settings.get("collection"))
    head = ["rank", "method"] + (["sequence"] if coll else []) + list(METRICS) + \
        [f"{k}_ci_{b}" for k in METRICS for b in ("lo", "hi")] + \
        ["TP", "FP", "FN", "N_gt", "N_pred", "frames", "compat", "radius", "file", "sha256"]
    w.writerow(head)
    s = report.settings
    tail = lambda m: [s["compat"], s["radius"], m.file, m.sha256]        # noqa: E731
    for i, m in enumerate(report.ranked(), 1):
        r = m.result
        ci = [m.ci.get(k, [None, None])[j] for k in METRICS for j in (0, 1)]
        w.writerow([i, m.name] + (["pooled"] if coll else []) + [_c(r.metrics[k]) for k in METRICS] + [_c(v) for v in ci]
                   + [r.counts[k] for k in ("TP", "FP", "FN", "N_gt", "N_pred")] + [r.n_frames] + tail(m))
        if not coll:
            continue
        mci = [m.macro_ci.get(k, [None, None])[j] for k in METRICS for j in (0, 1)]
        w.writerow([i, m.name, "mean"] + [_c(m.macro[k]) for k in METRICS] + [_c(v) for v in mci]
                   + [""] * 5 + [len(m.sequences)] + tail(m))
        for q in m.sequences:
            c = q["counts"]
            w.writerow([i, m.name, q["sequence"]] + [_c(q["metrics"][k]) for k in METRICS] + [""] * (2 * len(METRICS))
                       + [c[k] for k in ("TP", "FP", "FN", "N_gt", "N_pred")] + [q["frames"]] + tail(m))
    return buf.getvalue()


def _c(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return repr(float(v))


def per_frame_csv(report) -> str:
    """One row per (method, frame): counts and the frame's own MODA (percent, empty if no GT);
    on a collection a ``sequence`` column names each frame's sequence."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    coll = bool(report.settings.get("collection"))
    w.writerow(["method"] + (["sequence"] if coll else [])
               + ["frame", "n_gt", "n_pred", "tp", "fp", "fn", "ignored", "moda", "sum_1_minus_d_over_r"])
    for m in report.ranked():
        fc = m.result.frame_counts
        cols = [fc[k].tolist() for k in ("frame", "n_gt", "n_pred", "tp", "fp", "fn", "ignored", "sim")]
        seqs = fc["sequence"].tolist() if coll else [None] * len(cols[0])
        for seq, frame, n_gt, n_pred, tp, fp, fn, ign, sim in zip(seqs, *cols):
            moda = "" if n_gt == 0 else repr(100.0 * (1 - (fn + fp) / n_gt))
            w.writerow([m.name] + ([seq] if coll else []) + [frame, n_gt, n_pred, tp, fp, fn, ign, moda, repr(float(sim))])
    return buf.getvalue()


def json_document(report) -> dict:
    """The ``--json`` document (see docs/eval.md for its schema)."""
    return report.document()
