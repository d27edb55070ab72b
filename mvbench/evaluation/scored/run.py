"""Scored prediction files in ``mvbench eval``: the threshold protocol, AP and the curve.

A prediction file with a ``score`` column (CSV / JSON ``score``, or ``--score-column N`` of a
whitespace text file) is scored at the protocol's threshold: ``--threshold T`` (fixed),
``--threshold-from [NAME=]VAL_PRED`` (chosen on validation frames, default the last 10 % of
the train split), or neither (unknown: every prediction kept). The MODA, MODP, precision and
recall reported are strict ``evaluate`` on the predictions with score >= t (so the per-frame
counts and the paired bootstrap work unchanged); AP, mAP, the curve and the labelled oracle come
from :func:`mvbench.evaluation.scored.threshold_protocol.scored_report_and_curve`. Files without a
score column are scored exactly as before, and their JSON does not change.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.scored.ap import MAP_RADII

#: At most this many curve points go into the JSON (evenly spaced, the oracle's and the last kept).
CURVE_POINTS = 1000
#: The JSON metric keys of a scored method, after MODA, MODP, precision, recall.
AP_KEYS = ("AP", *(f"AP@{r:g}" for r in MAP_RADII), "mAP")


@dataclass
class ScoredOptions:
    """The scored options of one ``mvbench eval`` run, checked (``validation``: method name or None -> file)."""

    threshold: float | None = None
    validation: dict = field(default_factory=dict)
    val_frames: list | None = None
    plot_curves: str | None = None
    records: dict = field(default_factory=dict)      # validation file -> (record, curve), computed once
    boot: tuple = (0, 0, 95.0, 1)                    # AP's bootstrap: resamples, seed, level, block
    nuscenes_unit: str = "m"                         # the unit of the nuScenes block's thresholds

    @property
    def protocol(self) -> str:
        return "fixed" if self.threshold is not None else "validation" if self.validation else "unknown"

    @property
    def declared(self) -> bool:
        """Whether any option that needs scores was given."""
        return self.threshold is not None or bool(self.validation) or self.plot_curves is not None


def parse_options(options, plot_curves=None) -> ScoredOptions:
    """The scored options of a run (``options``: its checked :class:`mvbench.evaluation.options.EvalOptions`):
    each ``--threshold-from`` file named and checked readable before anything is read."""
    from mvbench.evaluation.options import SCORES_NEED_STRICT, SCORES_NEED_STRICT_HINT
    from mvbench.fileio import check_readable

    validation = {}
    for item in options.threshold_from:
        s = str(item)
        name, path = (s.split("=", 1) if "=" in s and not Path(s).exists() else (None, s))
        if name in validation:
            raise UsageError("--threshold-from given twice for " + (f"method {name!r}" if name else "the method"))
        validation[name] = check_readable(Path(path), "validation prediction file")
    if None in validation and len(validation) > 1:
        raise UsageError("--threshold-from: name every validation file (NAME=PATH) when there are several")
    opts = ScoredOptions(options.threshold_value, validation, options.val_frame_items, plot_curves or None,
                         nuscenes_unit=options.nuscenes_unit)
    if opts.declared and not options.scores_usable:
        raise UsageError(SCORES_NEED_STRICT, hint=SCORES_NEED_STRICT_HINT)
    return opts


def _expand_frames(items, known: list[int] | None) -> list[int]:
    """Ranges -> the known (annotated) frames inside them (every integer when none are known)."""
    out = set()
    for it in items:
        if isinstance(it, tuple):
            _, a, b = it
            out.update(f for f in known if a <= f <= b) if known is not None else out.update(range(a, b + 1))
        else:
            out.add(int(it))
    return sorted(out)


# ---------------------------------------------------------------------------------------------
def _val_ground_truth(G):
    """(GT columns of every annotated frame, the train split's frames or None) for validation."""
    from mvbench.datasets import load_dataset, standard_split

    if G.info.get("root") and "path" not in G.info:
        ds = load_dataset(Path(G.info["root"]), kind=G.kind)
        gt = ds.ground_truth("all")
        return {k: np.asarray(gt[k]) for k in ("frame", "x", "y")}, ds.split("train")
    train = standard_split(G.kind, None, "train") if G.kind else None
    return {k: np.asarray(G.df[k]) for k in ("frame", "x", "y")}, train


def _validation_record(opts: ScoredOptions, name: str, G, sc, fmt: str, layout_opts: dict):
    """(record, validation curve) of the method ``name`` (computed once per file)."""
    from mvbench.datasets.layout import split_train_val
    from mvbench.evaluation.files.layouts import resolve_layout
    from mvbench.evaluation.files.readers import read_raw, to_table
    from mvbench.evaluation.scored.threshold_protocol import threshold_from_validation
    from mvbench.fileio import sha256_file

    path = opts.validation.get(name, opts.validation.get(None))
    if path is None:
        raise UsageError(f"--threshold-from has no validation file for method {name!r}",
                         hint=f"add --threshold-from {name}=VAL_PRED")
    if path in opts.records:
        return opts.records[path]
    gt, train = _val_ground_truth(G)
    if opts.val_frames is not None:
        frames = _expand_frames(opts.val_frames, sorted(set(gt["frame"].tolist())))
    elif train:
        frames = split_train_val(train)[1]
    else:
        raise UsageError("no default validation frames: the GT has no dataset split",
                         hint="pass --val-frames (or --dataset NAME)")
    lay = resolve_layout(fmt, path, **layout_opts)
    pr = to_table(read_raw(path, lay), lay, G.grid, frames)
    if "score" not in pr:
        raise UsageError("the validation file has no score column", path,
                         hint="CSV/JSON 'score', or --score-column N for text")
    gt, pr = _apply_mask(gt, pr, sc)
    rec = threshold_from_validation(gt["frame"], _xy(gt), pr["frame"], _xy(pr), pr["score"], frames,
                                    sha256_file(path), sc.radius)
    opts.records[path] = rec
    return rec


def _xy(t) -> np.ndarray:
    return np.column_stack([np.asarray(t["x"], np.float64), np.asarray(t["y"], np.float64)])


def _apply_mask(gt: dict, pr: dict, sc):
    """GT / predictions inside the mask, as strict ``evaluate`` drops them (both / pred-only)."""
    if sc.mask is None:
        return gt, pr
    sel = lambda t, keep: {k: np.asarray(v)[keep] for k, v in t.items()}   # noqa: E731
    if sc.mask_mode == "both":
        gt = sel(gt, sc.mask.contains(_xy(gt)))
    return gt, sel(pr, sc.mask.contains(_xy(pr)))


def scores_unused(sc, opts: ScoredOptions) -> str | None:
    """Why a scored file's scores cannot be used with the scoring ``sc`` (the note said, every
    prediction then kept), or None: AP and the threshold curve need strict matching, no
    don't-care region and no ignored people; asking for a threshold there is an error."""
    if getattr(sc, "gt_ignore", None) is not None:
        if opts.declared:
            raise UsageError("--threshold/--threshold-from/--plot-curves with --gt-visible-in: AP and the threshold "
                             "curve know no ignored people", hint="score the thresholded file without scores")
        return "scores not used: AP and the threshold curve know no ignored people (--gt-visible-in); every prediction is kept"
    if sc.compat != "strict" or (sc.mask is not None and sc.mask_mode == "ignore"):
        return ("scores not used: AP and the threshold curve need --compat strict without --mask-mode ignore; "
                "every prediction is kept")
    return None


def score_method(name: str, pdf: dict, sc, opts: ScoredOptions, fmt: str, layout_opts: dict, notes: list):
    """(EvalResult at the protocol threshold, the scored report or None, its curve or None)."""
    if "score" not in pdf:
        if opts.declared:
            raise UsageError(f"method {name!r} has no score column, needed by --threshold/--threshold-from/--plot-curves",
                             hint="CSV/JSON 'score', or --score-column N for text")
        return sc.evaluate(pdf), None, None
    unused = scores_unused(sc, opts)
    if unused:
        notes.append(unused)
        return sc.evaluate(pdf), None, None
    from mvbench.datasets.forked import meanwhile
    from mvbench.evaluation.scored.threshold_protocol import scored_report_and_curve

    validation = _validation_record(opts, name, sc.G, sc, fmt, layout_opts)[0] if opts.validation else None
    G = sc.G
    gt, pr = _apply_mask({k: np.asarray(G.df[k]) for k in ("frame", "x", "y")}, pdf, sc)
    t = opts.threshold if opts.threshold is not None else (validation or {}).get("value")     # the protocol's
    with meanwhile(sc.evaluate, _kept(pdf, t)) as at_t:    # the strict evaluation there, by a child
        rep, curve = scored_report_and_curve(gt["frame"], _xy(gt), pr["frame"], _xy(pr), pr["score"], sc.radius,
                                             G.split_frames, opts.threshold, validation, *opts.boot,
                                             "drop" if sc.allow_extra_frames else "error", opts.nuscenes_unit)
        if rep["threshold"]["value"] == t:
            return at_t.result(), rep, curve
    return sc.evaluate(_kept(pdf, rep["threshold"]["value"])), rep, curve


def _kept(pdf: dict, t) -> dict:
    """The predictions scoring ``t`` or more (all of them for no threshold)."""
    return pdf if t is None else {k: np.asarray(v)[np.asarray(pdf["score"]) >= t] for k, v in pdf.items()}


# ---------------------------------------------------------------------------------------------
def method_document(d: dict, rep: dict) -> None:
    """Add a scored method's AP, protocol, oracle and (thinned) curve to its JSON object ``d``."""
    num = lambda v: None if v is None or not math.isfinite(v) else float(v)   # noqa: E731
    d["metrics"].update({k: num(rep[k]) for k in AP_KEYS})
    if rep.get("AP_CI"):
        d["ci"]["AP"] = [num(v) for v in rep["AP_CI"]]
    d["threshold"] = rep["threshold"]
    d["at_threshold"] = {k: (num(v) if isinstance(v, float) else v) for k, v in rep["at_threshold"].items()}
    d["oracle"] = {k: (num(v) if isinstance(v, float) else v) for k, v in rep["oracle"].items()}
    d["curve"] = thin_curve(rep["curve"], rep["oracle"]["threshold"])
    d["nuscenes"] = {k: num(v) for k, v in rep["nuscenes"].items()}
    d["notes"] = d["notes"] + [n for n in rep["notes"] if n not in d["notes"]]


def thin_curve(curve: dict, keep_t=None, n: int = CURVE_POINTS) -> dict:
    """At most ``n`` points of a curve's columns: evenly spaced, plus the first, the last and ``keep_t``'s."""
    t = curve["threshold"]
    if len(t) <= n:
        return curve
    idx = set(np.linspace(0, len(t) - 1, n - 1).round().astype(int).tolist())
    if keep_t is not None:
        idx.add(t.index(keep_t))
    idx = sorted(idx)
    cols = {k: ([v[i] for i in idx] if isinstance(v, list) else v) for k, v in curve.items()}
    return {**cols, "thinned_from": len(t)}


def settings_of(opts: ScoredOptions, any_scored: bool) -> dict:
    """The threshold protocol's keys of ``settings`` (none for a run without scores or scored
    options: its JSON is unchanged); ``score_column`` and ``nuscenes_unit`` are the options' own."""
    if not (any_scored or opts.declared):
        return {}
    out = {"threshold_protocol": opts.protocol, "threshold": opts.threshold}
    out["threshold_from"] = {(k or ""): str(v) for k, v in opts.validation.items()} or None
    out["val_frames"] = next(iter(opts.records.values()))[0]["val_frames"] if len(opts.records) == 1 else (
        {str(p): r[0]["val_frames"] for p, r in opts.records.items()} or None)
    return out


def table_lines(report) -> list[str]:
    """The terminal lines of the scored methods: AP, the protocol's threshold and the oracle."""
    lines = []
    for m in report.ranked():
        rep = getattr(m, "scored", None)
        if not rep:
            continue
        r = rep["threshold"]
        how = {"fixed": "fixed (--threshold)", "unknown": "unknown (every prediction kept)",
               "validation": f"validation ({len(r['val_frames'] or [])} frames)"}[r["protocol"]]
        t = "" if r["value"] is None else f" {r['value']:g}"
        o = rep["oracle"]
        unit = report.settings.get("nuscenes_unit", "m")
        nu = "" if unit == "m" else f" (thresholds in {unit})"
        lines.append(f"scored ({m.name}): AP {_pct(rep['AP'])}, mAP {_pct(rep['mAP'])}, "
                     f"nuScenes mAP {_pct(rep['nuscenes']['mAP'])}{nu}; threshold {how}{t}; "
                     f"{o['label']}: MODA {_pct(o['MODA'])} at {o['threshold'] if o['threshold'] is None else format(o['threshold'], 'g')}")
    return lines


def _pct(v) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.1f}"


def plot(report, opts: ScoredOptions, force: bool) -> None:
    """``--plot-curves PNG``: every scored method's curves, its protocol and oracle thresholds marked."""
    from mvbench.evaluation.scored.curves_plot import plot_curves

    ms = [m for m in report.methods if getattr(m, "curve", None) is not None]
    plot_curves({m.name: m.curve for m in ms}, {m.name: m.scored["threshold"]["value"] for m in ms},
                {m.name: m.scored["oracle"]["threshold"] for m in ms}, opts.plot_curves, force)
