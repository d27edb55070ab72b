"""``mvbench eval TRACKS --track --root COLLECTION``: one track file scored on every sequence of
a collection (:mod:`mvbench.datasets.collection`), per sequence, pooled and as the mean over
sequences, the way :mod:`mvbench.evaluation.collection` scores detections.

Each sequence is scored on its own by the one tracking evaluation
(:func:`mvbench.tracking.eval_files.score_table`): its ground-truth tracks are its annotations'
``personID`` on its frames of the split (GMVD's rule, ``Collection.split_frames``), ids split at
impossible jumps at its kind's frame rate, on its own grid. Track ids belong to their sequence:
the same id in two sequences is two tracks. Three figures come out per method:

- ``metrics``: pooled as TrackEval's ``combine_sequences`` pools sequences
  (:func:`mvbench.tracking.metrics.combine_sequences`): CLEAR's and identity's counts summed,
  then MOTA, MOTP, IDF1 ... from the totals; HOTA from the per-α sums of TP/FN/FP, AssA and LocA
  weighted by each sequence's TP;
- ``macro``: the plain mean over sequences of each metric;
- ``sequences``: one entry per sequence (its metrics and counts).

A track file names each row's ``sequence`` (CSV ``sequence,frame,id,x,y[,score]``, or a
``sequence`` field of each JSON record; the path as the split files name it, a leading ``./``
or ``GMVD_DATA/`` ignored), or PRED is a folder mirroring the tree with one track file per
sequence (``DIR/<sequence>.csv`` or a single file in ``DIR/<sequence>/``; the BEV MOT text in
that sequence's cells). Intervals and paired comparisons come from the two-level bootstrap of
:mod:`mvbench.tracking.collection_stats` (sequences, then frames in circular blocks).
``--compat motmetrics`` (one dataset's ``mot_bev.py``), ``--gt`` and ``--plot`` are refused.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mvbench.datasets.collection import sequence_error
from mvbench.errors import MvbenchError, UsageError
from mvbench.evaluation.collection import (drop_unscored, load_collection_gt, mirrors,
                                           no_sequence_column, normalise_name, sequence_mask, sequence_rows,
                                           tree_paths, tree_sha256)
from mvbench.evaluation.files.frameset import distinct
from mvbench.tracking.eval_files import TrackGT, TrackMethod, TrackReport, jump_warning, score_table
from mvbench.tracking.metrics import METRIC_KEYS

@dataclass
class CollectionScores:
    """A method's collection figures beside its pooled ones: each sequence's scored method (in
    collection order), their JSON entries, the mean over sequences and its intervals."""

    per: list                                   # [(sequence, TrackMethod)]
    sequences: list                             # [{sequence, frames, metrics, counts}]
    macro: dict
    macro_ci: dict = field(default_factory=dict)


def evaluate_track_collection(preds, o, out, warn, command) -> TrackReport:
    """``evaluate_tracks`` on a collection root (called by it; options and outputs already checked)."""
    from mvbench.evaluation.files.predfiles import expand_preds
    from mvbench.evaluation.run import read_inputs
    from mvbench.tracking.collection_stats import collection_statistics
    from mvbench.tracking.eval_report import check_outputs, write_outputs
    from mvbench.tracking.files import FORMATS

    if o.compat != "strict":          # (the options of one dataset were refused by evaluate_tracks)
        raise UsageError("--compat motmetrics reproduces one dataset's mot_bev.py: not with a collection",
                         hint="score a sequence alone with --root SEQUENCE_FOLDER, or leave --compat out")
    cg, gts, masks = load_sequences(o, warn)
    known = {s.name for s in cg.collection.sequences}
    methods = []
    for name, path, own_fmt in expand_preds(preds, formats=FORMATS, tree=lambda p: mirrors(p, known)):
        methods.append(score_method(name, Path(path), own_fmt or o.format, cg, gts, masks, o))
    comparisons, boot = collection_statistics(methods, gts, float(o.radius), o)
    settings = {**o.settings(), "dataset": None, "collection": True, "split": cg.split, "mask": o.mask,
                "mask_mode": o.mask_mode if o.mask else None, "gt_format": None,
                "frames_scored": cg.info["frames"], **boot}
    changes = [{"sequence": n, **c} for n, G in gts.items() for c in G.changes]
    info = {**cg.info, "annotations_sha256": cg.info["sha256"], "n_ids": sum(G.info["n_ids"] for G in gts.values()),
            "changes": len(changes)}
    report = TrackReport(settings, info, {n: G.tracks for n, G in gts.items()}, methods, comparisons,
                         o.command_line(preds) if command is None else command, [], changes, None)
    check_outputs({k: v for k, v in out.paths().items() if k != "--plot-curves"}, out.force,
                  read_inputs(methods, root=o.root))
    write_outputs(report, json_out=out.json_out, csv_out=out.csv_out, per_frame=out.per_frame, force=out.force)
    return report


def load_sequences(o, warn) -> tuple:
    """(CollectionGT, {sequence: TrackGT}, {sequence: mask or None}) of the split's sequences:
    each one's GT tracks on its split frames, ids split at jumps (each change warned, naming the
    sequence), GT outside its mask dropped with ``--mask-mode both``."""
    from mvbench.datasets.kinds import get_kind
    from mvbench.tracking.eval_files import inside_mask
    from mvbench.tracking.gt import split_jumps
    from mvbench.tracking.tracks import track_table

    cg = load_collection_gt(o.root, o.split, "strict")
    gts, masks = {}, {}
    for s in cg.sequences:
        g, rep = split_jumps({k: s.G.df[k] for k in ("frame", "id", "x", "y")}, get_kind(s.G.kind).frame_rate)
        g = track_table(g)
        changes = rep.to_dict("records")
        for c in changes:
            warn(f"sequence {s.name}: {jump_warning(c)}")
        mk = sequence_mask(o.mask, s.name, s.G.kind, s.G.grid)
        if mk is not None and o.mask_mode == "both":
            g = inside_mask(g, mk)
        info = {**s.G.info, "n_points": int(len(g)), "n_ids": int(distinct(g["id"]).size), "changes": len(changes)}
        gts[s.name] = TrackGT(g, s.G.grid, s.G.kind, np.asarray(s.G.split_frames, np.int64), info, changes)
        masks[s.name] = mk
    return cg, gts, masks


def sequence_tracks(path: Path, fmt: str, cg, gts: dict, allow_extra: bool) -> tuple[dict, list[str]]:
    """({sequence: (track table, format read as, label)}, warnings) of a track file with a
    ``sequence`` column or of a folder mirroring the collection; rows of sequences without split
    frames are an error, or dropped with a warning each under ``allow_extra``."""
    from mvbench.tracking.files import RowSubset, read_track_columns, track_format
    from mvbench.tracking.tracks import track_table

    known = {s.name for s in cg.collection.sequences}
    parts = {}
    if path.is_dir():
        for name, p in tree_paths(path, known, "track file").items():
            grid = gts[name].grid if name in gts else cg.collection.sequence(name).dataset.grid
            parts[name] = (_tree_file(p, fmt, grid, name), track_format(p, fmt), str(p))
    else:
        seq, table, lines = read_track_columns(path, fmt)
        if seq is None:
            raise no_sequence_column(path)
        read_as = track_format(path, fmt)
        for u, rows in sequence_rows(seq, known, path, lambda r: lines[r]).items():
            t = track_table({k: v[rows] for k, v in table.items()}, path, RowSubset(lines, rows))
            parts[u] = (t, read_as, f"{path} (sequence {u})")
    warnings = drop_unscored(parts, set(gts), cg.split, path, allow_extra, lambda v: len(v[0]), "track rows")
    return parts, warnings


def _tree_file(p: Path, fmt: str, grid, name: str):
    """One sequence's file of a mirrored folder; a ``sequence`` column in it must name that sequence."""
    from mvbench.errors import DataError
    from mvbench.tracking.files import RowSubset, read_track_columns, read_track_table
    from mvbench.tracking.tracks import track_table

    seq, table, lines = read_track_columns(p, fmt)
    if table is None:
        return read_track_table(p, fmt, grid=grid)
    if seq is not None:
        other = [v for v in distinct(seq) if normalise_name(v) != name]
        if other:
            raise DataError(f"its 'sequence' column names another sequence ({other[0]}) than its path ({name})", p)
    return track_table(table, p, RowSubset(lines, np.arange(len(table["frame"]))))


def score_method(name: str, path: Path, fmt: str, cg, gts: dict, masks: dict, o) -> TrackMethod:
    """One method: every sequence scored on its own, then pooled (``metrics``, ``counts``) with
    the per-sequence figures and their mean in ``collection``."""
    from mvbench.tracking.metrics import combine_sequences
    from mvbench.tracking.tracks import track_table

    parts, notes = sequence_tracks(path, fmt, cg, gts, bool(o.allow_extra_frames))
    per, docs = [], []
    for s, G in gts.items():
        t, read_as, label = parts.get(s, (None, "csv", f"{path} (sequence {s})"))
        if t is None:
            t = track_table({"frame": np.zeros(0, np.int64), "id": np.zeros(0, np.int64), "x": np.zeros(0),
                           "y": np.zeros(0)})
            notes.append(f"no tracks for sequence {s}: its {len(G.tracks)} GT rows count as missed")
        try:
            m = score_table(name, label, t, read_as, G, float(o.radius), masks[s], not o.no_check,
                            bool(o.allow_extra_frames), notes.append, "", fmt)
        except MvbenchError as e:
            raise sequence_error(e, s) from None
        notes += [f"sequence {s}: {n}" for n in m.notes]
        per.append((s, m))
        docs.append({"sequence": s, "frames": m.n_frames, "metrics": dict(m.metrics), "counts": dict(m.counts)})
    pooled = combine_sequences([m.score for _, m in per], float(o.radius))
    first = next(iter(parts.values()), (None, fmt, None))[1]
    out = TrackMethod(name, str(path), tree_sha256(path), first, {s: m.pred for s, m in per}, pooled.metrics,
                      pooled.counts, sum(m.n_frames for _, m in per), _per_frame(per), notes=notes,
                      outside_rows=sum(m.outside_rows for _, m in per), score=pooled)
    out.collection = CollectionScores(per, docs, macro_metrics([m.metrics for _, m in per]))
    return out


def macro_metrics(per: list[dict]) -> dict:
    """The mean over sequences of each metric (NaN when a sequence leaves it undefined; -inf
    when a sequence's MOTA is)."""
    out = {}
    for k in METRIC_KEYS:
        vals = [v for v in (m.get(k) for m in per) if v is not None]
        out[k] = float(np.mean(vals)) if vals and len(vals) == len(per) else math.nan
    return out


def _per_frame(per: list) -> dict:
    """Every sequence's per-frame CLEAR counts one after the other, with a ``sequence`` column."""
    cols = [c for c in (per[0][1].per_frame if per else {})]
    out = {c: np.concatenate([np.asarray(m.per_frame[c]) for _, m in per]) for c in cols}
    out["sequence"] = np.asarray([s for s, m in per for _ in range(len(m.per_frame.get("frame", ())))], dtype=object)
    return out
