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
#: notes of one method shown on a collection (one per sequence would bury the table; the JSON keeps them)
SHOWN_NOTES = 5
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
        if m.collection is not None:
            d.update(_collection_entries(m.collection))
        methods.append(d)
    gt_sha = (collection_gt_sha256(report.gt) if isinstance(report.gt, dict) else gt_tracks_sha256(report.gt))
    return {"mvbench_version": __version__, "task": "tracking", "command": report.command, "settings": report.settings,
            "gt": {**report.gt_info, "sha256": gt_sha},
            "gt_changes": [{k: _num(v) if k not in ("kind", "sequence") else v for k, v in c.items()}
                           for c in report.gt_changes],
            "methods": methods, "comparisons": report.comparisons}


def _collection_entries(c) -> dict:
    """A collection method's ``macro``, ``macro_ci`` and ``sequences`` (one entry per sequence)."""
    return {"macro": {k: _num(c.macro.get(k)) for k in METRIC_KEYS},
            "macro_ci": {k: [_num(v[0]), _num(v[1])] for k, v in c.macro_ci.items() if v is not None},
            "sequences": [{"sequence": q["sequence"], "frames": q["frames"],
                           "metrics": {k: _num(q["metrics"].get(k)) for k in METRIC_KEYS},
                           "counts": {k: _num(v) for k, v in q["counts"].items()}} for q in c.sequences]}


def collection_gt_sha256(gts: dict) -> str:
    """sha256 of a collection's GT tracks: each sequence's name and track-table hash, in order."""
    import hashlib
    from mvbench.tracking.gt import gt_tracks_sha256

    h = hashlib.sha256()
    for name, g in gts.items():
        h.update(f"{name} {gt_tracks_sha256(g)}\n".encode())
    return h.hexdigest()


def _f(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, (int,)) or (hasattr(v, "dtype") and v.dtype.kind in "iu"):
        return str(int(v))
    v = float(v)
    return "n/a" if math.isnan(v) else f"{v:.1f}"


def _cells(metrics: dict, ci: dict, have_ci: bool) -> list[str]:
    cells = []
    for k in TABLE_KEYS:
        v = _f(metrics.get(k))
        if have_ci and k in TABLE_CI_KEYS and ci.get(k):
            v += f" [{_f(ci[k][0])}, {_f(ci[k][1])}]"
        cells.append(v)
    return cells


def _rows(report, have_ci: bool, per_sequence: bool) -> list[list[str]]:
    """One row per method; on a collection its pooled row, its mean over sequences and (with
    ``per_sequence``) a row per sequence."""
    coll = bool(report.settings.get("collection"))
    rows = [[m.name + (" (pooled)" if coll else "")] + _cells(m.metrics, m.ci, have_ci) + [str(m.n_frames)]
            for m in report.ranked()]
    if not coll:
        return rows
    for m in report.ranked():
        c = m.collection
        rows.append([f"{m.name} (mean of {len(c.sequences)} sequences)"] + _cells(c.macro, c.macro_ci, have_ci) + [""])
    if per_sequence:
        for m in report.ranked():
            rows += [[f"{m.name} {q['sequence']}"] + _cells(q["metrics"], {}, False) + [str(q["frames"])]
                     for q in m.collection.sequences]
    return rows


def table(report, per_sequence: bool = False) -> str:
    """One row per method, ranked by IDF1 then HOTA, under a header naming the radius; on a
    collection the pooled rows, the means over sequences and (``per_sequence``) a row per
    method and sequence."""
    s = report.settings
    have_ci = any(m.ci for m in report.methods)
    head = ["method"] + [k + (" [CI]" if have_ci and k in TABLE_CI_KEYS else "") for k in TABLE_KEYS] + ["frames"]
    rows = _rows(report, have_ci, per_sequence)
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    gt = report.gt_info
    where = gt.get("path") or gt.get("root") or gt.get("dataset")
    mask = f"; mask {s['mask']} ({s['mask_mode']})" if s.get("mask") else ""
    mode = "motmetrics mode (mot_bev.py: GT frames only, their 1 m gate)" if s["compat"] == "motmetrics" \
        else "strict mode"
    where += f", {gt['sequences']} sequences" if s.get("collection") else ""
    lines = [f"mvbench eval --track: {mode}, radius {float(s['radius'])!r} m, GT {where} ({gt.get('split')}){mask}",
             "  ".join(h.ljust(w) for h, w in zip(head, widths)), "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    if have_ci:
        kind = "circular-block" if s.get("circular") else "moving-block"
        what = "two-level bootstrap (sequences, then " + kind + " frames)" if s.get("collection") \
            else kind + " frame bootstrap"
        lines.append(f"CIs: {what}, {s['bootstrap']} resamples, seed {s['seed']}, {s['ci']:g}%"
                     + (_blocks(s) if s.get("block") else "")
                     + ("; IDF1 and HOTA intervals shifted back by the resamples' lean" if s.get("interval") else ""))
    lines += _comparison_lines(report.comparisons)
    most = SHOWN_NOTES if s.get("collection") else None
    for m in report.ranked():
        lines += [f"note ({m.name}): {n}" for n in m.notes[:most]]
        if most is not None and len(m.notes) > most:
            lines.append(f"note ({m.name}): {len(m.notes) - most} more notes (the JSON's notes list every one)")
    return "\n".join(lines)


def _blocks(s: dict) -> str:
    if s.get("collection"):                  # each sequence's blocks leave it four (effective_block)
        return f", blocks of at most {s['block']} frames, at least four per sequence"
    return f", blocks of {s['block']} frames"


def _comparison_lines(comparisons: list) -> list[str]:
    def txt(p):
        return ", ".join(f"{k} {'n/a' if v is None else f'{v:.3f}'}" for k, v in p.items()) \
            if isinstance(p, dict) else ("n/a" if p is None else f"{p:.3f}")
    if not comparisons:
        return []
    lines = ["paired bootstrap, P(A > B):"]
    for c in comparisons:
        macro = f"  (mean over sequences: {txt(c['p_a_better_macro'])})" if "p_a_better_macro" in c else ""
        lines.append(f"  {c['a']} > {c['b']}: {txt(c['p_a_better'])}{macro}")
    return lines


def csv_text(report) -> str:
    """One row per method; on a collection a ``sequence`` column follows the method: its pooled
    row ('pooled'), its mean over sequences ('mean') and one row per sequence."""
    coll = bool(report.settings.get("collection"))
    ci_keys = sorted({k for m in report.methods for k in m.ci})
    head = ["method"] + (["sequence"] if coll else []) + ["file", "frames"] + list(METRIC_KEYS) \
        + [f"{k}_{e}" for k in ci_keys for e in ("lo", "hi")]
    out = [",".join(head)]

    def row(m, seq, frames, metrics, ci):
        vals = [_csv_name(m.name)] + ([_csv_name(seq)] if coll else []) + [_csv_name(m.file), str(frames)]
        vals += [_csv_val(metrics.get(k)) for k in METRIC_KEYS]
        for k in ci_keys:
            lo, hi = ci.get(k) or (None, None)
            vals += [_csv_val(lo), _csv_val(hi)]
        out.append(",".join(vals))

    for m in report.ranked():
        row(m, "pooled", m.n_frames, m.metrics, m.ci)
        if coll:
            c = m.collection
            row(m, "mean", len(c.sequences), c.macro, c.macro_ci)
            for q in c.sequences:
                row(m, q["sequence"], q["frames"], q["metrics"], {})
    return "\n".join(out) + "\n"


def _csv_name(s: str) -> str:
    s = str(s)
    return '"' + s.replace('"', '""') + '"' if any(c in s for c in ',"\n') else s


def _csv_val(v) -> str:
    v = _num(v)
    return "" if v is None else repr(v) if isinstance(v, float) else str(v)


def per_frame_csv(report) -> str:
    """The CLEAR counts of every scored frame, one row per method and frame (on a collection a
    ``sequence`` column names each frame's sequence)."""
    columns = (("sequence",) if report.settings.get("collection") else ()) + PER_FRAME_COLUMNS
    out = ["method," + ",".join(columns)]
    for m in report.ranked():
        pf = m.per_frame
        if not pf:
            continue
        cols = [[_csv_name(v) for v in pf[c].tolist()] if c == "sequence" else pf[c].tolist() for c in columns]
        name = _csv_name(m.name)
        out += [name + "," + ",".join(v if isinstance(v, str) else _csv_val(v) for v in row) for row in zip(*cols)]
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
