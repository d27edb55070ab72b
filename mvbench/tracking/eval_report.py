"""What ``mvbench eval --track`` prints and writes: the table, the JSON document (stable keys of
docs/tracking.md under each method's ``metrics``), the CSV (one row per method) and the
per-frame CLEAR counts."""
from __future__ import annotations

import math

from mvbench.evaluation.metrics import MetricNames
from mvbench.tracking.metrics import METRIC_KEYS

#: Columns of the table on the terminal (all keys are in the JSON and CSV).
TABLE_KEYS = MetricNames("tracking", "table")
#: Keys shown with their interval when the bootstrap ran.
TABLE_CI_KEYS = MetricNames("tracking", "ci_shown")
PER_FRAME_COLUMNS = ("frame", "gt", "pred", "matches", "switches", "misses", "false_positives", "dist_sum")


def _num(v):
    """JSON-safe number: NaN / inf -> None; ints stay ints."""
    if v is None:
        return None
    if isinstance(v, (bool, int)) or (hasattr(v, "dtype") and v.dtype.kind in "iu"):
        return int(v)
    v = float(v)
    return v if math.isfinite(v) else None


def json_document(report) -> dict:
    """The ``--json`` document. ``gt.sha256`` (what the tracking boards accept) is computed here,
    not when scoring: hashing the GT table costs ~0.3 s on 150 000 rows and only the JSON needs it."""
    from mvbench._version import __version__
    from mvbench.tracking.gt import gt_tracks_sha256

    methods = []
    for m in report.ranked():
        d = {"name": m.name, "file": m.file, "sha256": m.sha256, "format": m.format, "frames": m.n_frames,
             "metrics": {k: _num(m.metrics.get(k)) for k in METRIC_KEYS},
             "counts": {k: _num(v) for k, v in m.counts.items()},
             "ci": {k: [_num(v[0]), _num(v[1])] for k, v in m.ci.items() if v is not None},
             "pred_rows_outside_frames": int(m.outside_rows), "notes": list(m.notes)}
        if m.compat_summary is not None:
            d["compat_summary"] = {k: _num(v) for k, v in m.compat_summary.items()}
        if m.sequences:
            d["sequences"] = {str(q): {k: _num(v) for k, v in sm.items()} for q, sm in m.sequences.items()}
        methods.append(d)
    return {"mvbench_version": __version__, "task": "tracking", "command": report.command, "settings": report.settings,
            "gt": {**report.gt_info, "sha256": gt_tracks_sha256(report.gt)}, "gt_changes": [{k: _num(v) if k != "kind" else v for k, v in c.items()}
                                                 for c in report.gt_changes],
            "methods": methods, "comparisons": report.comparisons}


def _f(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, (int,)) or (hasattr(v, "dtype") and v.dtype.kind in "iu"):
        return str(int(v))
    v = float(v)
    return "n/a" if math.isnan(v) else f"{v:.1f}"


def table(report) -> str:
    """One row per method, ranked by IDF1 then HOTA, under a header naming the radius."""
    s = report.settings
    have_ci = any(m.ci for m in report.methods)
    head = ["method"] + [k + (" [CI]" if have_ci and k in TABLE_CI_KEYS else "") for k in TABLE_KEYS] + ["frames"]
    rows = []
    for m in report.ranked():
        cells = []
        for k in TABLE_KEYS:
            v = _f(m.metrics.get(k))
            if have_ci and k in TABLE_CI_KEYS and m.ci.get(k):
                v += f" [{_f(m.ci[k][0])}, {_f(m.ci[k][1])}]"
            cells.append(v)
        rows.append([m.name] + cells + [str(m.n_frames)])
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    gt = report.gt_info
    where = gt.get("path") or gt.get("root") or gt.get("dataset")
    mask = f"; mask {s['mask']} ({s['mask_mode']})" if s.get("mask") else ""
    mode = "motmetrics mode (mot_bev.py: GT frames only, their 1 m gate)" if s["compat"] == "motmetrics" \
        else "strict mode"
    lines = [f"mvbench eval --track: {mode}, radius {float(s['radius'])!r} m, GT {where} ({gt.get('split')}){mask}",
             "  ".join(h.ljust(w) for h, w in zip(head, widths)), "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    if have_ci:
        kind = "circular-block" if s.get("circular") else "moving-block"
        lines.append(f"CIs: {kind} frame bootstrap, {s['bootstrap']} resamples, seed {s['seed']}, {s['ci']:g}%"
                     + (f", blocks of {s['block']} frames" if s.get("block") else "")
                     + ("; IDF1 and HOTA intervals shifted back by the resamples' lean" if s.get("interval") else ""))
    if report.comparisons:
        lines.append("paired bootstrap, P(A > B):")
        for c in report.comparisons:
            p = c["p_a_better"]
            txt = ", ".join(f"{k} {'n/a' if v is None else f'{v:.3f}'}" for k, v in p.items()) \
                if isinstance(p, dict) else ("n/a" if p is None else f"{p:.3f}")
            lines.append(f"  {c['a']} > {c['b']}: {txt}")
    for m in report.ranked():
        lines += [f"note ({m.name}): {n}" for n in m.notes]
    return "\n".join(lines)


def csv_text(report) -> str:
    ci_keys = sorted({k for m in report.methods for k in m.ci})
    head = ["method", "file", "frames"] + list(METRIC_KEYS) + [f"{k}_{e}" for k in ci_keys for e in ("lo", "hi")]
    out = [",".join(head)]
    for m in report.ranked():
        vals = [_csv_name(m.name), _csv_name(m.file), str(m.n_frames)]
        vals += [_csv_val(m.metrics.get(k)) for k in METRIC_KEYS]
        for k in ci_keys:
            lo, hi = m.ci.get(k) or (None, None)
            vals += [_csv_val(lo), _csv_val(hi)]
        out.append(",".join(vals))
    return "\n".join(out) + "\n"


def _csv_name(s: str) -> str:
    s = str(s)
    return '"' + s.replace('"', '""') + '"' if any(c in s for c in ',"\n') else s


def _csv_val(v) -> str:
    v = _num(v)
    return "" if v is None else repr(v) if isinstance(v, float) else str(v)


def per_frame_csv(report) -> str:
    """The CLEAR counts of every scored frame, one row per method and frame."""
    out = ["method," + ",".join(PER_FRAME_COLUMNS)]
    for m in report.ranked():
        pf = m.per_frame
        if not pf:
            continue
        cols = [pf[c].tolist() for c in PER_FRAME_COLUMNS]
        name = _csv_name(m.name)
        out += [name + "," + ",".join(_csv_val(v) for v in row) for row in zip(*cols)]
    return "\n".join(out) + "\n"


def check_outputs(outputs: dict, force: bool, inputs: dict | None = None) -> None:
    """Every output writable, distinct and none an input (and --plot drawable), before anything is read."""
    from mvbench.evaluation.run import check_eval_outputs
    check_eval_outputs(outputs, force, inputs)


def write_outputs(report, json_out=None, csv_out=None, per_frame=None, plot=None, force: bool = False) -> None:
    """Write the report's files (``-`` = standard output); each one atomically."""
    from mvbench.fileio import write_json, write_text

    if json_out:
        write_json(json_out, json_document(report), force)
    if csv_out:
        write_text(csv_out, csv_text(report), force)
    if per_frame:
        write_text(per_frame, per_frame_csv(report), force)
    if plot:
        _plot(report, plot, force)


def _plot(report, path, force: bool) -> None:
    """Trails and identity switches of the best-ranked method (tracking.plots)."""
    from mvbench.tracking.plots import plot_tracks

    best = report.ranked()[0]
    plot_tracks(report.gt, best.pred, path, frames=report.frames,
                radius=report.settings["radius"], title=f"{best.name}: tracks and identity switches", force=force)
