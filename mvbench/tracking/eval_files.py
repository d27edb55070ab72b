"""``evaluate_tracks``: what ``mvbench eval TRACKS... --track`` does, as a Python function.

It takes the options both evaluations share (:class:`mvbench.tracking.options.TrackOptions`,
under the same names, with tracking's defaults) and the same outputs, and scores track files
instead of detection files: the ground-truth tracks (a dataset's annotations, or a GT track file), the
split, a mask, folders of methods, ranking by IDF1 then HOTA, JSON/CSV/per-frame outputs, the
bootstrap (through :mod:`mvbench.tracking.statistics` when present) and ``--plot`` (through
:mod:`mvbench.tracking.plots`). The layering: tracking sits above evaluation, so the command
layer picks this function when ``--track`` is given; ``evaluate_files(track=True)`` refuses
and names it. Detection-only options are refused, naming their flags, as the command does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.frameset import distinct
from mvbench.evaluation.options import Outputs
from mvbench.tracking.files import FORMATS
from mvbench.tracking.metrics import DEFAULT_RADIUS, METRIC_KEYS
from mvbench.tracking.options import DEFAULT_SPLIT, TrackOptions, gt_track_format


@dataclass
class TrackGT:
    """The ground-truth tracks and what scoring them needs."""

    tracks: object                  # TrackTable (mvbench.tracking.tracks), metres
    grid: object
    kind: str | None
    frames: object                  # evaluated frames (None: every frame with GT or predictions)
    info: dict
    changes: list = field(default_factory=list)     # ids split at jumps (tracking.gt.split_jumps)


@dataclass
class TrackMethod:
    """One scored track file: ``metrics`` with the stable keys of docs/tracking.md."""

    name: str
    file: str
    sha256: str
    format: str
    pred: object                    # the TrackTable as scored (metres; mask applied)
    metrics: dict
    counts: dict
    n_frames: int
    per_frame: dict = field(default_factory=dict)
    compat_summary: dict | None = None
    ci: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    outside_rows: int = 0           # prediction rows of frames that are not scored
    sequences: dict | None = None   # TrackTacular compat: each sequence's summary (the metrics are OVERALL's)
    score: object = None            # strict: the TrackScore (a collection pools them)
    collection: object = None       # a collection: tracking.collection.CollectionScores (macro, per sequence)


@dataclass
class TrackReport:
    """Everything ``mvbench eval --track`` reports; ``document()`` is the JSON of ``--json``."""

    settings: dict
    gt_info: dict
    gt: object
    methods: list
    comparisons: list
    command: str = ""
    warnings: list = field(default_factory=list)
    gt_changes: list = field(default_factory=list)
    frames: object = None           # the scored frames (None: every frame with GT or predictions)

    def ranked(self) -> list:
        """Methods sorted by IDF1, then HOTA (best first; undefined last), then by name."""
        def key(m):
            return (-_sortval(m.metrics.get("IDF1")), -_sortval(m.metrics.get("HOTA")), m.name)
        return sorted(self.methods, key=key)

    def document(self) -> dict:
        from mvbench.tracking.eval_report import json_document
        return json_document(self)


def _sortval(v) -> float:
    return -math.inf if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)


def evaluate_tracks(preds: Sequence[str], options: TrackOptions | None = None, outputs: Outputs | None = None, *,
                    warn: Callable[[str], None] | None = None, command: str | None = None, **kw) -> TrackReport:
    """Score track files (or folders of them) the way ``mvbench eval --track`` does.

    ``options`` (:class:`~mvbench.tracking.options.TrackOptions`) say how, ``outputs``
    (:class:`~mvbench.evaluation.options.Outputs`) what is written; the keyword form takes the
    command's options under their Python names and builds both (or changes those given).
    ``radius`` defaults to 1.0 m (the field's tracking gate); ``gt_format`` 'mvdet' (the
    detection default) reads the GT track file as 'auto'; ``compat='motmetrics'`` gives the
    numbers of EarlyBird's / TrackTacular's ``mot_bev.py``. ``block`` (bootstrap block length)
    defaults to the tracking statistics' own. Options that exist only for detection files
    (``axes``, ``unit``, ``frames``, ``origin``, ``sweep``, ...) are refused when set.
    """
    from mvbench.evaluation.run import given_inputs, is_collection, read_inputs
    from mvbench.tracking.eval_report import check_outputs, write_outputs
    from mvbench.tracking.options import track_arguments

    o, out = track_arguments(options, outputs, kw)
    collection = is_collection(o.root)
    if collection:                                  # its refusals before the extras' checks
        from mvbench.evaluation.collection import check_collection_options
        check_collection_options(o, out)
    paths = {k: v for k, v in out.paths().items() if k != "--plot-curves"}
    check_outputs(paths, out.force, given_inputs(preds, gt=o.gt, root=o.root, mask=o.mask))
    warnings: list[str] = []

    def _warn(msg):
        warnings.append(msg)
        if warn is not None:
            warn(msg)

    if collection:                                  # --gt is refused there, by name
        from mvbench.tracking.collection import evaluate_track_collection
        report = evaluate_track_collection(preds, o, out, _warn, command)
        report.warnings = warnings
        return report
    from mvbench.tracking.read_ahead import read_ahead
    ahead = read_ahead(preds, o)            # the first prediction file, read by a child meanwhile
    try:
        G = load_track_gt(o.dataset, o.root, o.gt, o.split, o.gt_format, o.compat, check=not o.no_check, warn=_warn)
        for c in G.changes:
            _warn(jump_warning(c))
        mk = _mask(o.mask, o.mask_grid, G, o.mask_mode)
        methods = []
        from mvbench.evaluation.files.predfiles import expand_preds
        for name, path, own_fmt in expand_preds(preds, exclude=[Path(o.gt)] if o.gt else [], formats=FORMATS):
            fmt = own_fmt or o.format
            methods.append(_score_file(name, path, fmt, G, o.compat, float(o.radius), mk, o.mask_mode,
                                       check=not o.no_check, allow_extra_frames=o.allow_extra_frames, warn=_warn,
                                       table=ahead and ahead.table(path, fmt)))
    finally:
        if ahead is not None:
            ahead.close()
    comparisons, boot = _statistics(G, methods, float(o.radius), o.compat, o.bootstrap, o.seed, o.block, o.ci, _warn)
    settings = {**_settings(o, G, mk), **{k: v for k, v in boot.items() if k != "resamples"}}
    report = TrackReport(settings, G.info, G.tracks, methods, comparisons,
                         o.command_line(preds) if command is None else command, warnings, G.changes, G.frames)
    check_outputs(paths, out.force, read_inputs(methods, gt=o.gt, root=o.root, mask=mk))
    write_outputs(report, json_out=out.json_out, csv_out=out.csv_out, per_frame=out.per_frame, plot=out.plot,
                  force=out.force)
    return report


def jump_warning(c: dict) -> str:
    """The warning of one GT id split at a jump (:func:`mvbench.tracking.gt.split_jumps`)."""
    return (f"ground truth id {c['id']} jumps {c['distance']:.2f} m in frames {c['frame_from']} -> "
            f"{c['frame_to']} ({c['speed']:.1f} m/s): {c['kind']}, scored as id {c['new_id']}")


def load_track_gt(dataset, root, gt, split, gt_format, compat="strict", check: bool = True, warn=None) -> TrackGT:
    """The GT tracks: the dataset's annotations (ids split at impossible jumps) or a GT track file.

    Frames: a dataset's split (default test); a GT file alone scores every frame of either
    table, or the dataset's split when ``split`` is given too. ``compat='motmetrics'`` keeps
    the GT as given, rows in file order, and scores its frames only (a TrackTacular GT file:
    the frames of all its sequences, as their loop does). A GT file without rows is an error;
    with a grid (``check``) one that looks misread too (:func:`mvbench.tracking.checks.check_tracks`).
    """
    from mvbench.fileio import sha256_file
    from mvbench.tracking.run import kind_grid_rate
    from mvbench.tracking.tracks import track_table

    keep = compat == "motmetrics"
    kind, grid, rate = kind_grid_rate(dataset, root)
    if gt is not None:
        fmt = gt_track_format(gt_format)
        if split is not None and kind is None:
            raise UsageError(f"--split {split} with --gt needs the dataset that numbers the split",
                             hint="pass --dataset or --root, or leave --split out (every frame of the GT file)")
        g, every = _gt_file(gt, fmt, grid, keep)
        from mvbench.tracking.checks import check_gt_rows, check_tracks
        check_gt_rows(g, gt)
        if check:
            from mvbench.tracking.files import track_format
            check_tracks(g, gt, track_format(gt, fmt), grid, what="GT rows", warn=warn)
        frames = _split_frames(dataset, root, kind, split) if split is not None and kind is not None else None
        info = {"path": str(gt), "file_sha256": sha256_file(gt), "format": fmt, "dataset": kind,
                "split": split or "every frame of the GT file"}
    elif dataset is None and root is None:
        raise UsageError("no ground truth: pass --dataset NAME, --root PATH or --gt FILE")
    else:
        from mvbench.datasets import find_dataset_root, load_dataset
        every = None
        r = find_dataset_root(dataset, root) if dataset else Path(root)
        ds = load_dataset(r, kind=kind if dataset else None)
        split = split or DEFAULT_SPLIT
        g, frames = ds.ground_truth(split), ds.split(split)
        kind, grid, rate = ds.kind, ds.grid, ds.frame_rate
        info = {"dataset": ds.kind, "root": str(r), "split": split}
    changes = []
    if not keep and kind is not None:
        from mvbench.tracking.gt import split_jumps
        g, rep = split_jumps(g, rate)
        changes = rep.to_dict("records")
    g = track_table(g, keep_order=keep)
    if keep:                                     # mot_bev.py: the GT frames (of every sequence)
        frames = every if every is not None else distinct(g["frame"])
    info.update({"n_points": len(g), "n_ids": int(distinct(g["id"]).size), "changes": len(changes)})
    return TrackGT(g, grid, kind, frames, info, changes)


def _gt_file(gt, fmt, grid, keep):
    """(tracks, frames) of a GT track file; a TrackTacular file in compat mode: its first
    sequence and the frames of all sequences (what their loop feeds every accumulator)."""
    from mvbench.tracking.files import is_tracktacular, read_sequences, read_track_table

    if keep and grid is not None and is_tracktacular(gt, fmt):
        seqs = read_sequences(gt, grid)
        frames = distinct(np.concatenate([t["frame"] for t in seqs.values()]))
        return next(iter(seqs.values())), frames
    return read_track_table(gt, fmt, grid=grid, keep_order=keep), None


def _split_frames(dataset, root, kind, split):
    from mvbench.datasets import load_dataset, standard_split

    if root is not None:
        return load_dataset(Path(root), kind=kind).split(split)
    return standard_split(kind, split=split)


def _mask(mask, mask_grid, G: TrackGT, mask_mode: str):
    """The mask (None without one); with mode 'both' the GT outside it is dropped here."""
    from mvbench.masks.maskfile import resolve_mask

    mk = resolve_mask(mask, G.kind, mask_grid, G.grid)
    if mk is not None and mask_mode == "both":
        G.tracks = inside_mask(G.tracks, mk)
    return mk


def inside_mask(t, mk):
    """The rows of track table ``t`` (a TrackTable) inside mask ``mk``."""
    keep = np.asarray(mk.contains(np.column_stack([t["x"], t["y"]])), bool)
    return t.take(keep)


def _score_file(name, path, fmt, G: TrackGT, compat, radius, mk, mask_mode, check: bool = True,
                allow_extra_frames: bool = False, warn=None, table=None) -> TrackMethod:
    """Read, check and score one track file (rows of other frames than the scored ones are
    noted; most rows there is an error, see :mod:`mvbench.tracking.checks`); ``table``: the
    file as :mod:`mvbench.tracking.read_ahead` read it already (strict)."""
    from mvbench.fileio import sha256_file
    from mvbench.tracking.files import is_tracktacular, read_track_table, track_format

    keep = compat == "motmetrics"
    if keep and G.grid is None:
        raise UsageError("--compat motmetrics works on grid cells: pass --dataset or --root")
    if keep and "path" in G.info and is_tracktacular(path, fmt) and mk is None:
        return _tracktacular(name, path, G)
    p = table if table is not None else read_track_table(path, fmt, grid=G.grid, keep_order=keep)
    if not keep:
        return score_table(name, path, p, track_format(path, fmt), G, radius, mk, check, allow_extra_frames, warn,
                           sha256_file(path), fmt)
    if check:
        from mvbench.tracking.checks import check_tracks
        check_tracks(p, path, track_format(path, fmt), G.grid, G.tracks, radius, warn=warn)
    p, notes, out = _cut_to_scored(p, path, G, mk, True)
    from mvbench.tracking.compat import mot_bev_compat
    s = mot_bev_compat(G.tracks, p, G.grid, frames=G.frames)
    return TrackMethod(name, str(path), sha256_file(path), fmt, p, compat_metrics(s), dict(s), int(len(G.frames)),
                       compat_summary=dict(s), notes=notes, outside_rows=out)


def score_table(name, path, p, read_as: str, G: TrackGT, radius, mk, check: bool, allow_extra_frames: bool, warn,
                sha: str, fmt: str) -> TrackMethod:
    """Check and score (strict) track table ``p``, read from ``path`` as ``read_as``, against
    G: the misread-file checks, the mask, the rows of unscored frames noted (most of them an
    error unless ``allow_extra_frames``), then every metric on G's frames."""
    from mvbench.tracking.checks import check_tracks
    from mvbench.tracking.metrics import score_tracks

    if check:
        check_tracks(p, path, read_as, G.grid, G.tracks, radius, warn=warn)
    p, notes, out = _cut_to_scored(p, path, G, mk, allow_extra_frames)
    s = score_tracks(G.tracks, p, radius, G.frames)
    m = TrackMethod(name, str(path), sha, fmt, p, s.metrics, s.counts, int(s.frames.size), s.per_frame,
                    notes=notes, outside_rows=out)
    m.score = s
    return m


def _cut_to_scored(p, path, G: TrackGT, mk, allow_extra: bool):
    """(the table inside the mask, notes, rows of unscored frames) of track table ``p``."""
    from mvbench.tracking.checks import check_frames

    if mk is not None:
        p = inside_mask(p, mk)
    notes, out = [], 0
    if G.frames is not None and len(p):
        out = check_frames(p, G.frames, path, allow_extra)
        if out:
            notes.append(f"{out} prediction row(s) in frames that are not scored (ignored)")
    return p, notes, out


def _tracktacular(name, path, G: TrackGT) -> TrackMethod:
    """TrackTacular's loop on its multi-sequence files: per-sequence summaries and OVERALL."""
    from mvbench.fileio import sha256_file
    from mvbench.tracking.compat import tracktacular_compat
    from mvbench.tracking.files import read_sequences

    preds = read_sequences(path, G.grid)
    per = tracktacular_compat(read_sequences(G.info["path"], G.grid), preds, G.grid)
    s = per.pop("OVERALL")
    first = next(iter(preds.values()))           # what --plot draws: the first sequence
    m = TrackMethod(name, str(path), sha256_file(path), "tracktacular", first,
                    compat_metrics(s), dict(s), int(np.asarray(G.frames).size), compat_summary=dict(s))
    m.sequences = per
    return m


def compat_metrics(s: dict) -> dict:
    """The stable keys from py-motmetrics' ``motchallenge_metrics`` summary (1 m gate): ratios in
    percent, MOTP_m in metres; HOTA and MODA/MODP are not part of that protocol (None)."""
    pct = {"MOTA": "mota", "IDF1": "idf1", "IDP": "idp", "IDR": "idr", "precision": "precision", "recall": "recall"}
    cnt = {"IDSW": "num_switches", "Frag": "num_fragmentations", "MT": "mostly_tracked",
           "PT": "partially_tracked", "ML": "mostly_lost"}
    m = {k: None for k in METRIC_KEYS}
    m.update({k: 100 * float(s[v]) for k, v in pct.items()})
    m.update({k: int(s[v]) for k, v in cnt.items()})
    m["MOTP_m"] = float(s["motp"])
    m["MOTP"] = 100 * (1 - float(s["motp"]) / DEFAULT_RADIUS)
    return m


def _statistics(G: TrackGT, methods, radius, compat, bootstrap, seed, block, ci, warn) -> list:
    """Bootstrap CIs (set on each method), the paired comparisons and the bootstrap's settings
    (block, circular, hota mode), by the tracking statistics."""
    if bootstrap <= 0 or not methods:
        return [], {}
    if compat != "strict":
        warn("no confidence intervals in --compat motmetrics (mot_bev.py has none)")
        return [], {}
    from mvbench.tracking.statistics import track_report

    kw = {} if block is None else {"block": block}
    rep = track_report(G.tracks, {m.name: m.pred for m in methods}, radius=radius, bootstrap=bootstrap,
                       seed=seed, ci=ci, frames=G.frames, **kw)
    for m in methods:
        m.ci = rep["methods"][m.name].get("ci", {})
    return rep.get("comparisons", []), rep.get("bootstrap", {})


def _settings(o: TrackOptions, G: TrackGT, mk) -> dict:
    """The ``settings`` object of the JSON document: the options' own, with what the run resolved
    (the dataset kind, the split, the mask file, the GT file's format) and the frames scored."""
    return {**o.settings(), "dataset": G.kind, "split": G.info.get("split"),
            "mask": (mk.path if mk is not None else None), "mask_mode": o.mask_mode if mk is not None else None,
            "gt_format": G.info.get("format"),
            "frames_scored": (int(np.asarray(G.frames).size) if G.frames is not None
                              else "every frame with GT or predictions")}
