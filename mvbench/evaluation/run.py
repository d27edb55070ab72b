"""``evaluate_files``: what ``mvbench eval`` does, as a Python function (the CLI only parses options).

Resolves the ground truth (dataset annotations or a gt.txt), reads every prediction file with
its layout, checks it, scores it, bootstraps, writes the requested outputs and returns an
:class:`EvalReport` whose ``document()`` is the stable JSON of docs/eval.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from mvbench.errors import UsageError, plain_numbers
from mvbench.evaluation.files.groundtruth import GroundTruth, load_ground_truth  # noqa: F401  (re-export)
from mvbench.evaluation.metrics import CI_METRICS, METRICS
from mvbench.evaluation.options import EvalOptions, Outputs
from mvbench.evaluation.files.predfiles import expand_preds
from mvbench.evaluation.scoring import EvalResult, evaluate, sweep_rows



def _frame_of(table):
    """The API's DataFrame of a column table (built on first use: scoring itself needs no pandas)."""
    if hasattr(table, "iloc") or table is None:
        return table
    import pandas as pd
    return pd.DataFrame(table)


@dataclass
class MethodResult:
    """One scored prediction file; ``pred`` is its DataFrame frame, x, y (metres, after frame conversion)."""

    name: str
    file: str
    sha256: str
    layout: str
    result: EvalResult
    format: str
    columns: object                 # the predictions as column arrays (what scoring used)
    ci: dict = field(default_factory=dict)
    sweep: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    scored: dict | None = None      # AP, threshold protocol, oracle, curve (a file with scores)
    curve: object = None            # its ThresholdCurve
    sequences: list | None = None   # a collection: one {sequence, frames, metrics, counts} per sequence
    macro: dict | None = None       # a collection: the mean over sequences of each metric
    macro_ci: dict = field(default_factory=dict)
    seq_results: list = field(default_factory=list)   # a collection: (sequence, EvalResult) pairs
    by_views: list | None = None    # --by-views: one entry per camera count (mvbench.evaluation.by_views)
    views_tables: dict | None = None    # --by-views: its per-frame bucket counts

    @property
    def pred(self):
        return _frame_of(self.columns)


@dataclass
class EvalReport:
    """Everything ``mvbench eval`` reports; ``document()`` is the JSON written by ``--json``."""

    settings: dict
    gt_info: dict
    gt_columns: object
    grid: object
    mask: object
    methods: list[MethodResult]
    comparisons: list[dict]
    command: str = ""
    warnings: list[str] = field(default_factory=list)

    @property
    def gt(self):
        """The ground truth as a DataFrame frame, x, y (metres)."""
        return _frame_of(self.gt_columns)

    def ranked(self) -> list[MethodResult]:
        """Methods sorted by MODA, best first (undefined MODA last), then by name."""
        def key(m):
            v = m.result.metrics["MODA"]
            return (1, 0.0, m.name) if v is None or math.isnan(v) else (0, -v, m.name)
        return sorted(self.methods, key=key)

    def document(self) -> dict:
        from mvbench._version import __version__

        methods = []
        for m in self.ranked():
            r = m.result
            d = {"name": m.name, "file": m.file, "sha256": m.sha256, "format": m.format, "layout": m.layout,
                 "frames": r.n_frames,
                 "metrics": {k: _num(r.metrics[k]) for k in METRICS},
                 "counts": {k: int(v) for k, v in r.counts.items()},
                 "ci": {k: [_num(v[0]), _num(v[1])] for k, v in m.ci.items()},
                 "notes": list(r.notes) + list(m.warnings)}
            if m.scored:
                from mvbench.evaluation.scored.run import method_document
                method_document(d, m.scored)
            if m.sequences is not None:
                d["macro"] = {k: _num(m.macro[k]) for k in METRICS}
                if m.macro_ci:
                    d["macro_ci"] = {k: [_num(v[0]), _num(v[1])] for k, v in m.macro_ci.items()}
                d["sequences"] = [{"sequence": q["sequence"], "frames": q["frames"],
                                   "metrics": {k: _num(q["metrics"][k]) for k in METRICS},
                                   "counts": {k: int(v) for k, v in q["counts"].items()}} for q in m.sequences]
            if m.by_views is not None:
                d["by_views"] = m.by_views
            if m.sweep:
                d["sweep"] = [{k: (_num(v) if isinstance(v, float) else v) for k, v in row.items()} for row in m.sweep]
            methods.append(d)
        return {"mvbench_version": __version__, "command": self.command, "settings": self.settings,
                "gt": self.gt_info, "methods": methods, "comparisons": self.comparisons}


def _num(v):
    """JSON-safe number: NaN / inf -> None."""
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Scoring:
    """How every prediction file is scored (the settings shared by all methods)."""

    G: GroundTruth
    compat: str
    radius: float
    mask: object
    mask_mode: str
    allow_extra_frames: bool
    check: bool
    gt_ignore: object = None        # --gt-visible-in: a bool per GT row (ignored people)

    def kwargs(self) -> dict:
        """Keyword arguments of :func:`evaluate` (and ``sweep_rows``) but the radius."""
        kw = dict(compat=self.compat, mask=self.mask, mask_mode=self.mask_mode, grid=self.G.grid)
        if self.compat == "strict":
            kw.update(frames=self.G.split_frames, extra_frames="drop" if self.allow_extra_frames else "error")
            if self.gt_ignore is not None:
                kw["gt_ignore"] = self.gt_ignore
        return kw

    def evaluate(self, pred) -> EvalResult:
        return evaluate(self.G.df, pred, self.radius, **self.kwargs())


def evaluate_files(preds: Sequence[str], options: EvalOptions | None = None, outputs: Outputs | None = None, *,
                   warn: Callable[[str], None] | None = None, command: str | None = None, **kw) -> EvalReport:
    """Score prediction files (or folders of them) the way ``mvbench eval`` does; see its --help.

    ``options`` (:class:`~mvbench.evaluation.options.EvalOptions`) say how, ``outputs``
    (:class:`~mvbench.evaluation.options.Outputs`) what is written (``-`` = standard output),
    after every check passed. The keyword form takes the command line's options under their
    Python names (``evaluate_files(preds, dataset="wildtrack", bootstrap=0, json_out="r.json")``)
    and builds both (or changes those given); ``origin`` ('X,Y' or a pair), ``sweep``
    ('START:STOP:STEP', one radius, or a list) and ``val_frames`` accept the command line's
    strings. ``command`` defaults to the canonical ``mvbench eval ...`` line of the options. Track
    files (``mvbench eval --track``) are :func:`mvbench.tracking.eval_files.evaluate_tracks`
    (tracking sits above evaluation). Scored files: :mod:`mvbench.evaluation.scored.run`.
    """
    from mvbench.evaluation.scored import run as scored_run
    from mvbench.evaluation.options import eval_arguments

    o, out = eval_arguments(options, outputs, kw)
    if out.plot_views and not o.by_views:
        raise UsageError("--plot-views draws --by-views: give both")
    collection = o.gt is None and is_collection(o.root)
    if collection:                                  # its refusals before the extras' checks
        from mvbench.evaluation.collection import check_collection_options
        check_collection_options(o, out)
    check_eval_outputs(out.paths(), out.force, given_inputs(preds, gt=o.gt, root=o.root, mask=o.mask,
                                                        threshold_from=o.threshold_from))
    sopts = scored_run.parse_options(o, out.plot_curves)
    sopts.boot = (int(o.bootstrap), int(o.seed), float(o.ci), int(o.block))
    warnings: list[str] = []

    def _warn(msg):
        msg = plain_numbers(msg)
        warnings.append(msg)
        if warn is not None:
            warn(msg)

    if collection:
        from mvbench.evaluation.collection_run import evaluate_collection
        report = evaluate_collection(preds, o, out, sopts, _warn, command)
        report.warnings = warnings
        return report
    from mvbench.evaluation.files.ahead import read_first_ahead
    ahead = read_first_ahead(preds, [Path(o.gt)] if o.gt else [], o.format, o.layout)   # read meanwhile
    try:
        report = _evaluate(preds, o, out, sopts, _warn, command, warnings, ahead)
    finally:
        if ahead is not None:
            ahead.close()
    return report


def _evaluate(preds, o, out, sopts, _warn, command, warnings, ahead) -> EvalReport:
    """evaluate_files on a ground truth of one dataset or file (``ahead``: the first
    prediction file being read, :mod:`mvbench.evaluation.files.ahead`)."""
    from mvbench.evaluation.scored import run as scored_run
    from mvbench.masks.maskfile import resolve_mask

    G = load_ground_truth(o.dataset, o.root, o.gt, o.split, o.gt_format, o.compat, _warn, o.camera_counts)
    _note_gt(G, o.compat, o.split, _warn)
    gt_ignore = _gt_rule(G, o.gt_visible_in)
    mk = resolve_mask(o.mask, G.kind or o.dataset, o.mask_grid, G.grid, o.root)
    if mk is not None and G.kind and mk.meta.get("dataset") and mk.meta["dataset"].rstrip("+") != G.kind.rstrip("+"):
        _warn(f"mask {mk.path} is for {mk.meta['dataset']}, the data is {G.kind}")
    sc = _Scoring(G, o.compat, float(o.radius), mk, o.mask_mode, bool(o.allow_extra_frames), not o.no_check,
                  gt_ignore)
    methods = []
    for name, path, own_fmt in expand_preds(preds, exclude=[Path(o.gt)] if o.gt else []):
        m = _score_file(name, path, own_fmt or o.format, o.layout, sc, sopts,
                        ahead.value(path, own_fmt or o.format) if ahead is not None else None)
        for s in m.warnings:
            _warn(s)
        if o.radii:
            m.sweep = sweep_rows(G.df, m.columns, o.radii, **sc.kwargs())
        if o.by_views:
            from mvbench.evaluation.by_views import entries, views_tables
            m.views_tables = views_tables(G, m.result, m.columns, mk, o.mask_mode)
            m.by_views = entries(m.views_tables, o.gt_visible_in)
        methods.append(m)
    comparisons = _bootstrap(methods, o.bootstrap, o.seed, o.block, o.compat, o.ci)
    settings = {**_settings(o, G, mk), **scored_run.settings_of(sopts, any(m.scored for m in methods))}
    report = EvalReport(settings, G.info, G.df, G.grid, mk, methods, comparisons,
                        o.command_line(preds) if command is None else command, warnings)
    check_eval_outputs(out.paths(), out.force, read_inputs(methods, gt=o.gt, root=o.root, mask=mk,
                                                       threshold_from=list(sopts.validation.values())))
    write_outputs(report, json_out=out.json_out, csv_out=out.csv_out, per_frame=out.per_frame, plot=out.plot,
                  plot_frame=o.plot_frame, force=out.force)
    if out.plot_curves:
        scored_run.plot(report, sopts, out.force)
    if out.plot_views:
        from mvbench.evaluation.by_views import plot_views
        plot_views(report, out.plot_views, out.force)
    return report


def is_collection(root) -> bool:
    """Whether ``--root`` names a collection of sequences (``eval --root COLLECTION``); False
    without a root, before the datasets package is imported."""
    if root is None:
        return False
    from mvbench.datasets.collection import looks_like_collection

    return looks_like_collection(root)


def _gt_rule(G: GroundTruth, k) -> np.ndarray | None:
    """--gt-visible-in K: the ignored GT rows (seen by fewer than K of the listed cameras), the
    rule recorded in the GT info; None without it."""
    if G.views is not None:
        G.info["rule"] = ("every annotated person (the field's convention)" if k is None else
                          f"people with a box in at least {k} of the {len(G.cameras)} listed cameras; the others "
                          "are ignored (a prediction matched to one counts neither way)")
    if k is None:
        return None
    if k > len(G.cameras):
        raise UsageError(f"--gt-visible-in {k} is more than the {len(G.cameras)} cameras listed",
                         hint="K counts cameras of --cameras (default: every camera)")
    ignored = np.asarray(G.views) < int(k)
    G.info["n_ignored"] = int(ignored.sum())
    return ignored


def check_eval_outputs(outputs: dict, force: bool, inputs: dict | None = None) -> None:
    """Every output writable, distinct and none an input (:func:`mvbench.fileio.check_outputs`), and
    the plotting options' extra installed, before anything is read or written."""
    from mvbench.extras import require
    from mvbench.fileio import check_outputs, is_stdout

    for opt in ("--plot", "--plot-curves", "--plot-views"):
        p = outputs.get(opt)
        if p and is_stdout(p):
            raise UsageError(f"{opt} - : a PNG is not written to standard output", hint="give a file name")
    check_outputs(outputs, inputs, force)
    for opt in ("--plot", "--plot-curves", "--plot-views"):
        if outputs.get(opt):
            require(f"mvbench eval {opt}", "matplotlib")


def given_inputs(preds, gt=None, root=None, mask=None, threshold_from=()) -> dict:
    """The inputs an eval run names on its command line that are paths as written (checked against
    the outputs before anything is read); :func:`read_inputs` adds the rest once they are resolved."""
    import os

    from mvbench.masks.maskfile import mask_files

    tf = [threshold_from] if isinstance(threshold_from, (str, Path)) else list(threshold_from or ())
    return {"PRED": [p for p in preds if os.path.lexists(str(p))], "--gt": gt, "--root": root,
            "--mask": mask_files(mask) if mask not in (None, "default") else None,
            "--threshold-from": [p for p in tf if os.path.lexists(str(p))]}


def read_inputs(methods, gt=None, root=None, mask=None, threshold_from=()) -> dict:
    """Every file an eval run read: the prediction files, the GT file or dataset, the mask files."""
    return {"PRED": [m.file for m in methods], "--gt": gt, "--root": root,
            "--mask": mask.files if mask is not None else None, "--threshold-from": threshold_from}


def _note_gt(G: GroundTruth, compat: str, split, warn) -> None:
    from mvbench.evaluation.files.checks import duplicate_rows

    if compat != "strict":
        G.info["split"] = "the frames of each prediction file (as the reference does)"
        if split is not None:
            warn(f"--split {split} only numbers frames (--frames split-index/offset) in {compat} mode: "
                 "the reference scores every predicted frame against the whole GT")
    if G.kind is not None and G.df is not None:
        nd = duplicate_rows(G.df)
        if nd:
            warn(f"ground truth has {nd} duplicate row(s) (same frame and position)")


def _score_file(name: str, path: Path, fmt: str, layout_opts: dict, sc: _Scoring, sopts=None,
                raw=None) -> MethodResult:
    """Read, check and score one prediction file (``raw``: its RawTable, read already)."""
    from mvbench.evaluation.files.layouts import resolve_layout
    from mvbench.evaluation.files.readers import read_raw
    from mvbench.fileio import sha256_file

    lay = resolve_layout(fmt, path, **layout_opts)
    raw = read_raw(path, lay) if raw is None else raw
    if raw.sequence is not None:
        raise UsageError("the file has a 'sequence' column: it is scored against a collection", path,
                         hint="pass --root COLLECTION (a folder with train_datapath.csv / test_datapath.csv)")
    pdf, mw = prepare_table(raw, lay, sc.G, sc.check)
    del raw                         # the file's own numbers: re-read only if the check below needs them
    res, scored, curve = score_table(name, path, pdf, lay, sc, sopts, fmt, layout_opts, mw,
                                     lambda: read_raw(path, lay))
    return MethodResult(name, str(path), sha256_file(path), lay.describe(), res, lay.name, pdf, warnings=mw,
                        scored=scored, curve=curve)


def prepare_table(raw, lay, G: GroundTruth, check: bool) -> tuple[dict, list[str]]:
    """(the predictions in metres, warnings): ``raw`` converted with ``lay`` on G's grid and split,
    its spread and area checked (``check``), duplicate rows counted."""
    from mvbench.evaluation.files.checks import check_area, check_spread, duplicate_rows
    from mvbench.evaluation.files.readers import to_table

    pdf = to_table(raw, lay, G.grid, G.split_frames)
    mw: list[str] = []
    if G.grid is not None and check:
        check_spread(pdf, raw, lay, G.grid, "predictions", G.split_frames)
        check_area(pdf, raw, lay, G.grid, "predictions", G.split_frames, mw.append)
    nd = duplicate_rows(pdf)
    if nd:
        mw.append(f"{raw.path}: {nd} duplicate row(s) (same frame and position); each counts, so at most one can match")
    return pdf, mw


def score_table(name: str, path, pdf: dict, lay, sc: _Scoring, sopts, fmt: str, layout_opts: dict, mw: list,
                reread: Callable) -> tuple:
    """(EvalResult, scored report or None, curve or None) of one prediction table ``pdf`` read
    from ``path`` with ``lay``; ``reread()`` gives its raw numbers again for the layout check."""
    G = sc.G
    n = len(pdf["frame"])
    try:
        if sc.compat != "strict":
            _check_compat_frames(pdf, G, sc.compat, path, mw)
        from mvbench.evaluation.scored.run import ScoredOptions, score_method
        res, scored, curve = score_method(name, pdf, sc, sopts or ScoredOptions(), fmt, layout_opts, mw)
    except UsageError as e:
        if e.path is None:
            raise UsageError(e.detail, path, hint=e.hint) from None
        raise
    if sc.compat == "strict" and n:
        covered = np.isin(G.split_frames, pdf["frame"]).sum()
        if covered < 0.5 * len(G.split_frames):
            mw.append(f"{path}: predictions cover only {covered} of the {len(G.split_frames)} scored frames; "
                      "GT in the others counts as missed (the references score only predicted frames: --compat pyeval)")
    nk = n if scored is None else res.counts["N_pred"]        # scored: the predictions kept at the threshold
    if sc.check and G.grid is not None and nk >= 20 and res.counts["TP"] < 0.2 * nk:
        _refuse_if_another_layout_fits(reread(), lay, pdf, res, sc, path)
    return res, scored, curve


def _refuse_if_another_layout_fits(raw, lay, pdf, res: EvalResult, sc: _Scoring, path) -> None:
    """Few matches: if another axis/unit reading matches GT well, the file was read wrongly."""
    from mvbench.evaluation.files.checks import check_fit

    G = sc.G
    gf = np.asarray(G.df["frame"])
    keep = np.isin(gf, pdf["frame"])
    gt_frames = {"frame": gf[keep], "x": np.asarray(G.df["x"])[keep], "y": np.asarray(G.df["y"])[keep]}
    check_fit(raw, lay, G.grid, gt_frames, res.counts["TP"], len(pdf["frame"]), sc.radius, G.split_frames)


def _bootstrap(methods: list[MethodResult], bootstrap: int, seed: int, block: int, compat: str,
               ci: float) -> list[dict]:
    """Frame-bootstrap CIs of every method (set on it) and the pairwise P(A better than B)."""
    from mvbench.evaluation.statistics import p_better, paired_bootstrap, percentile_ci

    comparisons: list[dict] = []
    if bootstrap <= 0 or not methods:
        return comparisons
    union = np.unique(np.concatenate([m.result.frames for m in methods]))
    from mvbench.bounds import check_block_fits
    check_block_fits(int(block), union.size)
    mats = []
    for m in methods:
        cm = np.zeros((union.size, 5))
        cm[np.searchsorted(union, m.result.frames)] = m.result.counts_matrix()
        mats.append(cm)
    views = [m for m in methods if m.views_tables is not None]
    if views:
        from mvbench.evaluation.by_views import add_cis, stacked_columns
        cols = [stacked_columns(m.views_tables, union) for m in views]
        samples, extra = paired_bootstrap(mats, bootstrap, seed, block, compat, extra=np.hstack(cols))
        lo = 0
        for m, c in zip(views, cols):
            add_cis(m.by_views, extra[:, lo:lo + c.shape[1]], ci)
            lo += c.shape[1]
    else:
        samples = paired_bootstrap(mats, bootstrap, seed, block, compat)
    boot = {}
    for m, smp in zip(methods, samples):
        m.ci = {k: percentile_ci(smp[k], ci) for k in CI_METRICS}
        boot[m.name] = smp["MODA"]
    ranked = sorted(methods, key=lambda m: (-_sortval(m.result.metrics["MODA"]), m.name))
    for i, a in enumerate(ranked):
        for b in ranked[i + 1:]:
            comparisons.append({"a": a.name, "b": b.name, "p_a_better": p_better(boot[a.name], boot[b.name])})
    return comparisons


def _settings(o: EvalOptions, G: GroundTruth, mk) -> dict:
    """The ``settings`` object of the JSON document: the options' own, with what the run resolved
    (the dataset kind, the split, the mask file) and the number of frames scored."""
    split_frames = G.split_frames
    return {**o.settings(), "dataset": G.kind, "split": G.info.get("split"),
            "mask": (mk.path if mk is not None else None), "mask_mode": o.mask_mode if mk is not None else None,
            "frames_scored": (len(split_frames) if o.compat == "strict" and split_frames is not None
                              else "predicted frames")}


def write_outputs(report: EvalReport, json_out=None, csv_out=None, per_frame=None, plot=None,
                  plot_frame: int | None = None, force: bool = False) -> None:
    """Write the report's files (``-`` = standard output); each one atomically."""
    from mvbench.evaluation import report as rep
    from mvbench.fileio import write_json, write_text

    if json_out:
        write_json(json_out, rep.json_document(report), force)
    if csv_out:
        write_text(csv_out, rep.csv_text(report), force)
    if per_frame:
        write_text(per_frame, rep.per_frame_csv(report), force)
    if plot:
        from mvbench.evaluation.plots import plot_frame as _plot
        _plot(report, plot, plot_frame, force)


def _sortval(v):
    return -math.inf if v is None or (isinstance(v, float) and math.isnan(v)) else v


def _check_compat_frames(pdf, G: GroundTruth, compat: str, path, mw: list) -> None:
    """pyeval/matlab: prediction frames absent from the GT are scored as the reference scores them
    (--allow-extra-frames changes nothing here), with a warning saying what the reference did."""
    from mvbench.evaluation.compat.frames import frames_without_gt_warning

    if len(pdf["frame"]) == 0:
        return
    msg = frames_without_gt_warning(pdf["frame"], G.df["frame"], compat, G.split_frames)
    if msg:
        mw.append(f"{path}: {msg}")
