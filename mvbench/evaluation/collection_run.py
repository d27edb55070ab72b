"""The run of ``mvbench eval PRED --root COLLECTION`` (:mod:`mvbench.evaluation.collection` holds
its parts): every method read, checked and scored per sequence, then pooled, averaged and
bootstrapped over sequences and frames."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mvbench.datasets.collection import sequence_error
from mvbench.errors import MvbenchError, UsageError
from mvbench.evaluation.collection import (CollectionGT, load_collection_gt,
                                           macro_metrics, mirrors, pooled_result, sequence_counts,
                                           sequence_mask, sequence_tables, tree_sha256)
from mvbench.evaluation.files.frameset import distinct
from mvbench.evaluation.metrics import CI_METRICS


#: warnings of one method printed at most (one per sequence would bury the table on 53 sequences)
SHOWN_WARNINGS = 5


def evaluate_collection(preds, o, out, sopts, warn, command):
    """``evaluate_files`` on a collection root (called by it; same arguments, already checked)."""
    from mvbench.evaluation.files.predfiles import expand_preds
    from mvbench.evaluation.run import (EvalReport, _gt_rule, _Scoring, _settings, check_eval_outputs, read_inputs,
                                        write_outputs)

    views = o.camera_counts
    ahead: dict = {}
    cg = load_collection_gt(o.root, o.split, o.compat, views,
                            meanwhile=lambda c: ahead.update(_read_first_ahead(preds, o, c)))
    scs = {s.name: _Scoring(s.G, o.compat, float(o.radius), sequence_mask(o.mask, s.name, s.G.kind, s.G.grid),
                            o.mask_mode, bool(o.allow_extra_frames), not o.no_check, _gt_rule(s.G, o.gt_visible_in))
           for s in cg.sequences}
    if o.gt_visible_in is not None:
        cg.info["n_ignored"] = sum(s.G.info.get("n_ignored", 0) for s in cg.sequences)
        cg.info["rule"] = cg.sequences[0].G.info["rule"]
    if views is not None:
        names = {tuple(s.G.info["cameras"]) for s in cg.sequences}
        cg.info["cameras"] = list(names.pop()) if len(names) == 1 else ["each sequence's " + (o.cameras or "all")]
    known = {s.name for s in cg.collection.sequences}
    methods = []
    for name, path, own_fmt in expand_preds(preds, tree=lambda p: mirrors(p, known)):
        m = _score_method(name, Path(path), own_fmt or o.format, o.layout, cg, scs, sopts, o, ahead)
        for s in m.warnings[:SHOWN_WARNINGS]:
            warn(s)
        if len(m.warnings) > SHOWN_WARNINGS:
            warn(f"{path}: {len(m.warnings) - SHOWN_WARNINGS} more warnings on other sequences "
                 "(the JSON's notes of the method list every one)")
        methods.append(m)
    comparisons = _bootstrap(methods, cg, o)
    settings = {**_settings(o, _pseudo_gt(cg), None), "dataset": None, "collection": True,
                "mask": o.mask, "mask_mode": o.mask_mode if o.mask else None,
                "frames_scored": cg.info["frames"]}
    from mvbench.evaluation.scored import run as scored_run
    settings.update(scored_run.settings_of(sopts, any(m.scored for m in methods)))
    report = EvalReport(settings, cg.info, _gt_columns(cg), None, None, methods, comparisons,
                        o.command_line(preds) if command is None else command, [])
    check_eval_outputs(out.paths(), out.force, read_inputs(methods, root=o.root,
                                                           threshold_from=list(sopts.validation.values())))
    write_outputs(report, json_out=out.json_out, csv_out=out.csv_out, per_frame=out.per_frame, force=out.force)
    return report


def _read_first_ahead(preds, o, c) -> dict:
    """The first method's prediction file read while the collection's sequences are read in
    other processes (:func:`mvbench.evaluation.collection.read_ahead`); nothing where listing
    the methods fails (that error comes at its usual point)."""
    from mvbench.evaluation.collection import read_ahead
    from mvbench.evaluation.files.ahead import first_prediction
    from mvbench.evaluation.matching import strict  # noqa: F401  (imported here, meanwhile)

    known = {s.name for s in c.sequences}
    first = first_prediction(preds, o.format, tree=lambda p: mirrors(p, known))
    return {} if first is None else read_ahead(*first, o.layout, c)


def _pseudo_gt(cg: CollectionGT):
    from mvbench.evaluation.files.groundtruth import GroundTruth
    return GroundTruth(None, None, None, None, {"split": cg.split})


def _gt_columns(cg: CollectionGT) -> dict:
    parts = [s.G.df for s in cg.sequences]
    out = {"sequence": _repeated([s.name for s in cg.sequences], [len(s.G.df["frame"]) for s in cg.sequences])}
    for k in ("frame", "x", "y", "id"):
        out[k] = np.concatenate([np.asarray(p[k]) for p in parts])
    return out


def _repeated(names: list[str], counts: list[int]) -> np.ndarray:
    """Each of ``names`` ``counts`` times, one after the other, as an object array."""
    return np.repeat(np.array(names, dtype=object), counts)


def _empty(has_score: bool) -> dict:
    t = {"frame": np.zeros(0, np.int64), "x": np.zeros(0), "y": np.zeros(0)}
    if has_score:
        t["score"] = np.zeros(0)
    return t


def _score_method(name, path: Path, fmt, layout_opts, cg: CollectionGT, scs: dict, sopts, o, ahead=None):
    """One method's MethodResult: ``result`` pooled, ``sequences`` / ``macro`` beside it
    (``ahead``: files read before their turn, :func:`mvbench.evaluation.collection.read_ahead`)."""
    from mvbench.evaluation.run import MethodResult, prepare_table, score_table

    parts, mw = sequence_tables(path, fmt, layout_opts, cg, bool(o.allow_extra_frames), ahead)
    tables, lays = {}, {}
    for s in cg.sequences:
        if s.name not in parts:
            continue
        raw, lay = parts[s.name]
        try:
            tables[s.name], w = prepare_table(raw, lay, s.G, scs[s.name].check)
        except MvbenchError as e:
            raise sequence_error(e, s.name) from None
        lays[s.name] = (lay, raw)
        mw += w
    has_score = any("score" in t for t in tables.values())
    scored = curve = None
    if has_score:
        _check_in_split(tables, cg, scs, path, mw)
        scored, curve, tables = _pooled_scored(name, path, tables, cg, scs, sopts, fmt, layout_opts, mw)
    def score(s):                       # one sequence: (its result, its warnings)
        pdf, w = tables.get(s.name), []
        if pdf is None:
            pdf = _empty(False)
            w.append(f"{path}: no predictions for sequence {s.name}: its {len(s.G.df['frame'])} GT points count as missed"
                     if o.compat == "strict" else f"{path}: no predictions for sequence {s.name}")
        lay, raw = lays.get(s.name, (None, None))
        try:
            res, _, _ = score_table(name, f"{path} (sequence {s.name})", pdf, lay, scs[s.name], None, fmt,
                                    layout_opts, w, lambda raw=raw: raw)
        except MvbenchError as e:
            raise sequence_error(e, s.name) from None
        return res, w
    results, seq_docs, views_seq = [], [], []
    for s, (res, w) in zip(cg.sequences, _each_sequence(score, cg, tables)):
        mw += w
        pdf = tables[s.name] if s.name in tables else _empty(False)
        results.append((s.name, res))
        seq_docs.append({"sequence": s.name, "frames": res.n_frames, "metrics": dict(res.metrics),
                         "counts": dict(res.counts)})
        if o.by_views:
            from mvbench.evaluation.by_views import views_tables
            views_seq.append((s.name, views_tables(s.G, res, pdf, scs[s.name].mask, o.mask_mode)))
    pooled = pooled_result(results, o.compat)
    lay0 = next(iter(lays.values()))[0] if lays else None
    by_views = None
    if o.by_views:                      # the buckets of every sequence's people, pooled
        from mvbench.evaluation.by_views import entries
        by_views = entries(_stack_views([vt for _, vt in views_seq]), o.gt_visible_in)
    m = MethodResult(name, str(path), tree_sha256(path), lay0.describe() if lay0 else "", pooled,
                     lay0.name if lay0 else fmt, _pooled_columns(tables), warnings=mw, scored=scored, curve=curve)
    m.sequences = seq_docs
    m.by_views = by_views
    m.views_seq = dict(views_seq)       # each sequence's bucket tables: the bootstrap's extra columns
    m.macro = macro_metrics(results)
    m.seq_results = results
    return m


#: a collection whose sequences hold at least this many GT and predicted points, together, is
#: scored by a forked process per core (below it, starting them costs more than they save)
PARALLEL_POINTS = 50_000


def _each_sequence(score, cg: CollectionGT, tables: dict) -> list:
    """``[score(s) for s in cg.sequences]``, by forked processes taking the sequences in turn
    when there are many (:func:`mvbench.datasets.forked.map_shares`: a sequence that fails is
    scored again here, in order, so the first one's error is raised)."""
    from mvbench.datasets.collection import PARALLEL_FROM
    from mvbench.datasets.forked import map_shares

    seqs = cg.sequences
    cost = [len(s.G.df["frame"]) + len(tables.get(s.name, {"frame": ()})["frame"]) for s in seqs]
    out = None
    if len(seqs) >= PARALLEL_FROM and sum(cost) >= PARALLEL_POINTS:
        out = map_shares(score, seqs, cost)
    return [score(s) for s in seqs] if out is None else out


def _stack_views(tables: list[dict]) -> dict:
    """Bucket tables of several sequences one under the other (rigs with fewer cameras padded
    with empty buckets)."""
    nb = max(vt["n_gt"].shape[1] for vt in tables)
    return {k: (np.concatenate([vt[k] for vt in tables]) if k == "frames" else
                np.vstack([_padded(vt[k], nb) for vt in tables])) for k in tables[0]}


def _padded(a: np.ndarray, nb: int) -> np.ndarray:
    """Bucket columns ``a`` widened to ``nb`` buckets with empty ones."""
    return np.pad(a, ((0, 0), (0, nb - a.shape[1])))


def _pooled_columns(tables: dict) -> dict:
    names = list(tables)
    out = {"sequence": _repeated(names, [len(tables[n]["frame"]) for n in names])}
    for k in ("frame", "x", "y", "score"):
        if names and all(k in tables[n] for n in names):
            out[k] = np.concatenate([np.asarray(tables[n][k]) for n in names])
    return out


def _check_in_split(tables: dict, cg: CollectionGT, scs: dict, path, mw: list) -> None:
    """Strict: a prediction on a frame outside its sequence's split is refused, or dropped with
    --allow-extra-frames (what strict ``evaluate`` does, checked here because the pooled scored
    run sees frames keyed by sequence)."""
    for s in cg.sequences:
        t = tables.get(s.name)
        if t is None or scs[s.name].compat != "strict":
            continue
        inside = np.isin(t["frame"], s.G.split_frames)
        if inside.all():
            continue
        bad = np.unique(t["frame"][~inside])
        if not scs[s.name].allow_extra_frames:
            raise UsageError(f"sequence {s.name}: predictions on {bad.size} frame(s) outside its {cg.split} frames "
                             f"(e.g. {int(bad[0])})", path, hint="--allow-extra-frames drops them")
        mw.append(f"{path}: sequence {s.name}: {int((~inside).sum())} predictions outside its {cg.split} frames dropped")
        tables[s.name] = {k: np.asarray(v)[inside] for k, v in t.items()}


def _keys(cg: CollectionGT) -> dict:
    """Sequence -> the offset that keeps its frame numbers apart from every other sequence's
    (over the whole collection, so test and validation frames share one key space)."""
    out, off = {}, 0
    for s in cg.collection.sequences:
        out[s.name] = off
        off += max(s.annotated, default=0) + 1
    return out


def _flat(parts: dict, offsets: dict, cols=("frame", "x", "y")) -> dict:
    names = [n for n in parts if n in offsets]
    out = {}
    for k in cols:
        vals = [np.asarray(parts[n][k]) + (offsets[n] if k == "frame" else 0) for n in names]
        out[k] = np.concatenate(vals) if vals else np.zeros(0)
    out["frame"] = out["frame"].astype(np.int64)
    return out


def _pooled_scored(name, path, tables, cg, scs, sopts, fmt, layout_opts, mw):
    """AP, threshold protocol and curve on every sequence's predictions at once (frames keyed by
    sequence); the tables come back cut at the protocol's threshold, without their scores."""
    from mvbench.evaluation.scored.run import _apply_mask, _xy, scores_unused
    from mvbench.evaluation.scored.threshold_protocol import scored_report_and_curve

    s0 = scs[cg.sequences[0].name]
    unused = next(filter(None, (scores_unused(sc, sopts) for sc in scs.values())), None)
    if unused:
        mw.append(unused)
        return None, None, {n: {k: v for k, v in t.items() if k != "score"} for n, t in tables.items()}
    offsets = _keys(cg)
    gts, prs = {}, {}
    for s in cg.sequences:
        gt = {k: np.asarray(s.G.df[k]) for k in ("frame", "x", "y")}
        gts[s.name], prs[s.name] = _apply_mask(gt, tables.get(s.name, _empty(True)), scs[s.name])
    missing = [n for n, t in prs.items() if "score" not in t]
    if missing:
        raise UsageError(f"sequence {missing[0]} has no score column while others have one", path)
    g, p = _flat(gts, offsets), _flat(prs, offsets, ("frame", "x", "y", "score"))
    frames = sorted(int(f) + offsets[s.name] for s in cg.sequences for f in s.G.split_frames)
    validation = _validation(name, sopts, cg, fmt, layout_opts, offsets, s0.radius) if sopts.validation else None
    rep, curve = scored_report_and_curve(g["frame"], _xy(g), p["frame"], _xy(p), p["score"], s0.radius, frames,
                                         sopts.threshold, validation, *sopts.boot, "drop", sopts.nuscenes_unit)
    t = rep["threshold"]["value"]
    cut = {}
    for n, tb in tables.items():
        keep = np.ones(len(tb["frame"]), bool) if t is None else np.asarray(tb["score"]) >= t
        cut[n] = {k: np.asarray(v)[keep] for k, v in tb.items() if k != "score"}
    return rep, curve, cut


def _validation(name, sopts, cg: CollectionGT, fmt, layout_opts, offsets: dict, radius: float):
    """The threshold record chosen on the validation file over every train sequence's held-out
    frames (the last 10 % of its train frames; never a test frame). Rows of the file on other
    sequences or frames are left out."""
    from mvbench.datasets.layout import split_train_val
    from mvbench.evaluation.collection import _split_by_sequence
    from mvbench.evaluation.files.readers import to_table
    from mvbench.evaluation.scored.run import _xy
    from mvbench.evaluation.scored.threshold_protocol import threshold_from_validation
    from mvbench.fileio import sha256_file

    vpath = sopts.validation.get(name, sopts.validation.get(None))
    if vpath is None:
        raise UsageError(f"--threshold-from has no validation file for method {name!r}",
                         hint=f"add --threshold-from {name}=VAL_PRED")
    val = {s.name: split_train_val(s.train_frames)[1] for s in cg.collection.sequences if len(s.train_frames) >= 10}
    if not val:
        raise UsageError("no validation frames: no sequence of the collection has 10 or more train frames", cg.root)
    parts = _split_by_sequence(Path(vpath), fmt, layout_opts, {s.name for s in cg.collection.sequences})
    gts, prs = {}, {}
    for n, vf in val.items():
        ds = cg.collection.sequence(n).dataset
        gt = ds.ground_truth(vf)
        gts[n] = {k: np.asarray(gt[k]) for k in ("frame", "x", "y")}
        if n in parts:
            raw, lay = parts[n]
            t = to_table(raw, lay, ds.grid, None)
            if "score" not in t:
                raise UsageError("the validation file has no score column", vpath,
                                 hint="CSV/JSON 'score', or --score-column N for text")
            keep = np.isin(t["frame"], vf)
            prs[n] = {k: np.asarray(v)[keep] for k, v in t.items()}
    if not prs:
        raise UsageError("the validation file has no rows on the train sequences' validation frames", vpath,
                         hint="predict the collection's train sequences (their last 10 % of train frames)")
    g, p = _flat(gts, offsets), _flat(prs, offsets, ("frame", "x", "y", "score"))
    frames = [f + offsets[n] for n, vf in val.items() for f in vf]
    return threshold_from_validation(g["frame"], _xy(g), p["frame"], _xy(p), p["score"], frames,
                                     sha256_file(vpath), radius)[0]


def _views_columns(methods, cg: CollectionGT, frames: dict) -> tuple[list[np.ndarray], int]:
    """(per sequence, every method's bucket tables side by side on the sequence's frame list,
    each widened to the collection's largest camera count + 1; that bucket count)."""
    from mvbench.evaluation.by_views import TABLES, stacked_columns

    nb = max(vt["n_gt"].shape[1] for m in methods for vt in m.views_seq.values())
    out = []
    for s in cg.sequences:
        cols = []
        for m in methods:
            vt = m.views_seq[s.name]
            cols.append(stacked_columns({**vt, **{k: _padded(vt[k], nb) for k in TABLES}}, frames[s.name]))
        out.append(np.hstack(cols))
    return out, nb


def _bootstrap(methods, cg: CollectionGT, o) -> list[dict]:
    """Two-level bootstrap CIs (pooled ``ci``, macro ``macro_ci``) and paired comparisons."""
    from mvbench.evaluation.statistics import p_better, percentile_ci, two_level_bootstrap

    if int(o.bootstrap) <= 0 or not methods:
        return []
    frames = {}
    for s in cg.sequences:
        fr = [m_res.frames for m in methods for n, m_res in m.seq_results if n == s.name]
        frames[s.name] = distinct(np.concatenate(fr)) if fr else np.zeros(0, np.int64)
    mats = [sequence_counts(m.seq_results, frames) for m in methods]
    extra, nb = _views_columns(methods, cg, frames) if o.by_views else (None, 0)
    got = two_level_bootstrap(mats, int(o.bootstrap), int(o.seed), int(o.block), o.compat, extra)
    pooled, macro = got[:2]
    for i, (m, ps, ms) in enumerate(zip(methods, pooled, macro)):
        m.ci = {k: percentile_ci(ps[k], float(o.ci)) for k in CI_METRICS}
        m.macro_ci = {k: percentile_ci(ms[k], float(o.ci)) for k in CI_METRICS}
        if extra is not None:           # --by-views: each bucket's recall and precision, same draws
            from mvbench.evaluation.by_views import add_cis
            add_cis(m.by_views, got[2][:, 4 * nb * i:4 * nb * (i + 1)], float(o.ci))
    from mvbench.evaluation.run import _sortval
    order = sorted(range(len(methods)), key=lambda i: (-_sortval(methods[i].result.metrics["MODA"]), methods[i].name))
    out = []
    for a_i, a in enumerate(order):
        for b in order[a_i + 1:]:
            out.append({"a": methods[a].name, "b": methods[b].name,
                        "p_a_better": p_better(pooled[a]["MODA"], pooled[b]["MODA"]),
                        "p_a_better_macro": p_better(macro[a]["MODA"], macro[b]["MODA"])})
    return out
