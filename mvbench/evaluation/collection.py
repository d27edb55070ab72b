"""``mvbench eval PRED --root COLLECTION``: one prediction file scored on every sequence of a
collection (:mod:`mvbench.datasets.collection`), per sequence, pooled and as the mean over sequences.

Each sequence is scored on its own, against its own ground truth on its own grid, exactly as
``mvbench eval`` scores one dataset (``--compat pyeval`` is then MVDet's evaluator per sequence,
which is how GMVD scores). Three figures come out per method:

- ``metrics``: pooled, from the counts summed over every frame of every sequence;
- ``macro``: the plain mean over sequences of MODA, MODP, precision and recall (GMVD's figure);
- ``sequences``: one entry per sequence (its metrics and counts).

A prediction is a CSV / JSON file whose rows name their ``sequence`` (the sequence folder's
path relative to the root, as the split files name it; a leading ``./`` or ``GMVD_DATA/`` is
ignored) or a folder mirroring the tree with one file per sequence (``DIR/<sequence>.txt`` or a
single file in ``DIR/<sequence>/``). Confidence intervals and paired comparisons use the
two-level bootstrap of :func:`mvbench.evaluation.statistics.two_level_bootstrap`. A scored file
gets its AP, threshold protocol and curve on the pooled predictions (frames keyed by sequence),
then every sequence is scored at that one threshold.
"""
from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mvbench.errors import DataError, MvbenchError, UsageError
from mvbench.evaluation.files.groundtruth import GroundTruth
from mvbench.evaluation.metrics import METRICS, clear_mod
from mvbench.evaluation.scoring import EvalResult

#: options that describe one dataset's frame or a radius sweep: refused with a collection
_ONE_DATASET = {"plot": "--plot", "plot_frame": "--plot-frame", "sweep": "--sweep", "gt": "--gt",
                "frames": "--frames", "plot_curves": "--plot-curves", "plot_views": "--plot-views"}


@dataclass
class SequenceGT:
    """One scored sequence: its name, its ground truth (own grid, own split frames) and Dataset."""

    name: str
    G: GroundTruth


@dataclass
class CollectionGT:
    root: Path
    split: str
    collection: object
    sequences: list[SequenceGT]
    info: dict

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.sequences]


def normalise_name(text: str) -> str:
    """A sequence as a prediction file names it -> the collection's name for it."""
    from mvbench.datasets.collection import DATA_DIR, normalise_path

    parts = normalise_path(text)
    if len(parts) > 1 and parts[0] == DATA_DIR:
        parts = parts[1:]
    return "/".join(parts)


def load_collection_gt(root, split: str | None, compat: str = "strict", views: str | None = None,
                       meanwhile=None) -> CollectionGT:
    """Every sequence of ``split`` (default test) with its ground truth on its frames of the split
    (compat modes: its whole gt.txt, every annotated frame, as GMVD's evaluator reads it).
    ``views`` ('' = every camera, or a --cameras list): each sequence's per-person camera
    counts too (numbers only where every sequence has the same cameras). ``meanwhile(collection)``
    runs while forked processes read the sequences (:func:`mvbench.datasets.collection.read_truths`)."""
    from mvbench.datasets.collection import check_camera_list, load_collection, read_truths

    sp = split or "test"
    c = load_collection(root)
    frames = c.split_frames(sp)
    if not frames:
        raise UsageError(f"the collection has no {sp} frames (its split files name no sequence for {sp})", root)
    if views is not None:
        check_camera_list(c, list(frames), views)
    truths = read_truths(c, {n: (fr if compat == "strict" else "all") for n, fr in frames.items()}, views,
                         None if meanwhile is None else lambda: meanwhile(c))
    seqs, h, hs, n_points = [], hashlib.sha256(), hashlib.sha256(), 0
    for name, fr in frames.items():
        t = truths[name]
        n_points += len(t.columns["frame"])
        h.update(f"{name} {t.sha256}\n".encode())
        hs.update(f"{name} {','.join(str(int(f)) for f in fr)}\n".encode())
        info = {"dataset": t.kind, "root": str(c.sequence(name).root), "sequence": name, "split": sp,
                "n_points": int(len(t.columns["frame"]))}
        G = GroundTruth(t.columns, t.grid, t.kind, list(fr), info, t.views, t.cameras)
        if t.cameras is not None:
            info["cameras"] = [cam.name for cam in t.cameras]
        seqs.append(SequenceGT(name, G))
    info = {"collection": str(Path(root)), "root": str(Path(root)), "split": sp,
            "split_files": [str(f) for f in c.split_files], "sequences": len(seqs), "sha256": h.hexdigest(),
            "split_sha256": hs.hexdigest(),
            "n_points": n_points, "frames": sum(len(s.G.split_frames) for s in seqs)}
    return CollectionGT(Path(root), sp, c, seqs, info)


# ---------------------------------------------------------------------------------------------
# predictions -> one raw table per sequence
# ---------------------------------------------------------------------------------------------
def sequence_tables(path: Path, fmt: str, layout_opts: dict, cg: CollectionGT,
                    allow_extra: bool, ahead: dict | None = None) -> tuple[dict, list[str]]:
    """({sequence: (raw table, layout)}, warnings) of one prediction file or mirrored folder;
    ``ahead``: what :func:`read_ahead` read of it (its tables, or the error to raise here)."""
    known = {s.name for s in cg.collection.sequences}
    done = (ahead or {}).pop((path, fmt), None)
    if isinstance(done, MvbenchError):
        raise done
    if done is not None:
        parts = done
    elif path.is_dir():
        parts = _tree_files(path, known)
    else:
        parts = _split_by_sequence(path, fmt, layout_opts, known)
    warnings = drop_unscored(parts, set(cg.names), cg.split, path, allow_extra, lambda v: len(v[0]), "predictions")
    return parts, warnings


def drop_unscored(parts: dict, scored: set, split: str, path, allow_extra: bool, size, what: str) -> list[str]:
    """Remove from ``parts`` ({sequence: rows}) the sequences without ``split`` frames: an error
    naming the first, or with ``allow_extra`` one warning each (``size(rows)``: how many rows)."""
    warnings = []
    for name in [n for n in parts if n not in scored]:
        n = size(parts[name])
        if not allow_extra:
            raise UsageError(f"{n} {what} of sequence {name}, which has no {split} frames", path,
                             hint=f"--allow-extra-frames drops them (e.g. a file with every split's {what})")
        warnings.append(f"{path}: {n} {what} of sequence {name} (no {split} frames) dropped")
        del parts[name]
    return warnings


def sequence_rows(values, known: set, path, line_of) -> dict[str, np.ndarray]:
    """{sequence: its row indices, in file order} of a ``sequence`` column (each spelling
    normalised once, not each row); an unknown sequence is a DataError at ``line_of(row)``."""
    values = np.asarray(values, dtype=object)
    heads = np.flatnonzero(np.r_[True, values[1:] != values[:-1]]) if len(values) else np.zeros(0, np.int64)
    index: dict = {}                                          # spelling -> code, in order of first use
    run_codes = [index.setdefault(v, len(index)) for v in values[heads].tolist()]     # rows come in runs
    codes = np.repeat(np.asarray(run_codes, np.int64), np.diff(np.r_[heads, len(values)]))
    spelled = list(index)
    names = [normalise_name(v) for v in spelled]
    for k, u in enumerate(names):
        if u not in known:
            raise DataError(f"unknown sequence {spelled[k]!r}: no split file names it", path,
                            line_of(int(np.argmax(codes == k))),
                            hint="sequences are named as the split files name them, e.g. " + sorted(known)[0])
    order = np.argsort(codes, kind="stable")                 # rows of each spelling, in file order
    bounds = np.searchsorted(codes[order], np.arange(len(names) + 1))
    rows: dict[str, list] = {}
    for k, u in enumerate(names):
        rows.setdefault(u, []).append(order[bounds[k]:bounds[k + 1]])
    return {u: np.sort(np.concatenate(r)) if len(r) > 1 else r[0] for u, r in rows.items()}


def read_ahead(path: Path, fmt: str, layout_opts: dict, c) -> dict:
    """{(path, fmt): its tables by sequence, or the MvbenchError reading it raised} of one
    prediction file of collection ``c``, read before its turn (while the ground truth is read in
    other processes); :func:`sequence_tables` takes it, and raises the error at the point where
    reading the file would have raised it. A folder is not read ahead."""
    if path.is_dir():
        return {}
    try:
        return {(path, fmt): _split_by_sequence(path, fmt, layout_opts, {s.name for s in c.sequences})}
    except MvbenchError as e:
        return {(path, fmt): e}


def _split_by_sequence(path: Path, fmt: str, layout_opts: dict, known: set) -> dict:
    from mvbench.evaluation.files.layouts import resolve_layout
    from mvbench.evaluation.files.readers import read_raw
    from mvbench.evaluation.files.textparse import line_of_row

    lay = resolve_layout(fmt, path, **layout_opts)
    raw = read_raw(path, lay)
    if raw.sequence is None:
        raise no_sequence_column(path)
    rows = sequence_rows(raw.sequence, known, path, lambda r: f"record {r}" if lay.kind == "json"
                         else line_of_row(path, r, skip_header=True))
    return {u: (raw.subset(r, f"{path} (sequence {u})"), lay) for u, r in rows.items()}


def no_sequence_column(path) -> UsageError:
    return UsageError("no 'sequence' column: scored against a collection, each row names its sequence", path,
                      hint="a CSV/JSON column 'sequence' (e.g. DATASETS/scene5/config1/seq1), or PRED a folder "
                           "mirroring the collection's tree with one file per sequence")


def mirrors(p: Path, known: set) -> bool:
    """Whether a folder PRED mirrors the collection (one method) rather than holds one file per method."""
    if any(q.is_dir() for q in p.iterdir() if not q.name.startswith(".")):
        return True
    return any(normalise_name(q.with_suffix("").name) in known for q in p.iterdir())


def tree_paths(folder: Path, known: set, what: str = "prediction file") -> dict[str, Path]:
    """{sequence: file} of a folder mirroring the collection: DIR/<sequence>.<ext> or one file in
    DIR/<sequence>/ (.txt, .csv, .json); a file naming no sequence, or two for one, is an error."""
    from mvbench.evaluation.files.predfiles import PRED_SUFFIXES
    from mvbench.fileio import check_readable

    found: dict[str, Path] = {}
    for p in sorted(folder.rglob("*")):
        if p.is_dir() or p.name.startswith(".") or p.suffix.lower() not in PRED_SUFFIXES:
            continue
        rel = p.relative_to(folder)
        cands = [normalise_name(rel.with_suffix("").as_posix()), normalise_name(rel.parent.as_posix())]
        name = next((c for c in cands if c in known), None)
        if name is None:
            raise DataError("unknown sequence: the file's path names no sequence of the split files", p,
                            hint=f"one file per sequence: {folder}/<sequence>.txt, e.g. {folder}/{sorted(known)[0]}.txt")
        if name in found:
            raise DataError(f"two files for sequence {name} (also {found[name]})", p)
        found[name] = check_readable(p, what)
    if not found:
        raise UsageError(f"no {what}s in the folder (one per sequence: DIR/<sequence>.txt)", folder)
    return found


def tree_sha256(path: Path) -> str:
    """A file's sha256; a folder's (mirroring a collection): of its files' relative paths and
    hashes (what the JSON records and the leaderboard re-checks)."""
    from mvbench.fileio import sha256_file

    path = Path(path)
    if not path.is_dir():
        return sha256_file(path)
    h = hashlib.sha256()
    for p in sorted(q for q in path.rglob("*") if q.is_file()):
        h.update(f"{p.relative_to(path).as_posix()} {sha256_file(p)}\n".encode())
    return h.hexdigest()


def _tree_files(folder: Path, known: set) -> dict:
    """A folder mirroring the collection, each file read as a detection file."""
    from mvbench.evaluation.files.layouts import resolve_layout
    from mvbench.evaluation.files.readers import read_raw

    out = {}
    for name, p in tree_paths(folder, known).items():
        lay = resolve_layout("auto", p)
        raw = read_raw(p, lay)
        if raw.sequence is not None and any(normalise_name(v) != name for v in raw.sequence):
            raise DataError(f"its 'sequence' column names another sequence than its path ({name})", p)
        out[name] = (raw, lay)
    return out


# ---------------------------------------------------------------------------------------------
# pooled and macro figures
# ---------------------------------------------------------------------------------------------
def pooled_result(results: list[tuple[str, EvalResult]], compat: str) -> EvalResult:
    """One EvalResult over every frame of every sequence: per-frame counts side by side (with a
    ``sequence`` column), totals summed, metrics from the totals by ``compat``'s rules."""
    keys = ("frame", "n_gt", "n_pred", "tp", "fp", "fn", "sim", "ignored")
    fc = {k: np.concatenate([r.frame_counts[k] for _, r in results]) if results else np.zeros(0) for k in keys}
    fc["sequence"] = np.asarray([n for n, r in results for _ in range(r.n_frames)], dtype=object)
    counts = {k: int(sum(r.counts[k] for _, r in results)) for k in ("TP", "FP", "FN", "N_gt", "N_pred")}
    vals = clear_mod(counts["TP"], counts["FP"], counts["FN"], counts["N_gt"], float(np.sum(fc["sim"])), compat)
    metrics = {k: float(vals[k]) for k in METRICS}
    notes = []
    for n, r in results:
        notes += [f"{n}: {t}" for t in r.notes]
    empty = {"frame": np.zeros(0, np.int64), "gt": np.zeros(0, np.int64), "pred": np.zeros(0, np.int64),
             "distance": np.zeros(0)}
    radius = results[0][1].radius if results else 0.5
    return EvalResult(compat, radius, metrics, counts, fc, empty, notes, results[0][1].mask_mode if results else None)


def macro_metrics(results: list[tuple[str, EvalResult]]) -> dict[str, float]:
    """The mean over sequences of each metric (NaN when one sequence leaves it undefined)."""
    return {k: float(np.mean([r.metrics[k] for _, r in results])) if results else math.nan for k in METRICS}


def sequence_counts(results: list[tuple[str, EvalResult]], frames: dict[str, np.ndarray]) -> list[np.ndarray]:
    """Each sequence's (n_frames, 5) count matrix on the frames ``frames[name]`` (zero rows where
    the method scored no such frame): what the two-level bootstrap resamples."""
    out = []
    for n, r in results:
        fr = frames[n]
        cm = np.zeros((fr.size, 5))
        if r.n_frames:
            cm[np.searchsorted(fr, r.frames)] = r.counts_matrix()
        out.append(cm)
    return out


def check_collection_options(o, out) -> None:
    """Options that name one dataset's frame, a sweep or a GT file are refused with a collection."""
    for name, flag in _ONE_DATASET.items():
        v = getattr(o, name, None) if hasattr(o, name) else getattr(out, name, None)
        if v not in (None, (), False):
            raise UsageError(f"{flag} is not available with a collection (--root names a folder of sequences)",
                             hint="score one sequence by passing its folder as --root")
    if o.mask not in (None,) and o.mask != "default" and not Path(o.mask).is_dir():
        raise UsageError("--mask with a collection is a folder of masks mirroring it: DIR/<sequence>.mask.json",
                         o.mask)


def sequence_mask(spec, name: str, kind, grid):
    """The mask of one sequence: None, the kind's default ('default'), or DIR/<sequence>.mask.json."""
    from mvbench.masks.maskfile import load_mask, resolve_mask

    if spec is None:
        return None
    if spec == "default":
        return resolve_mask("default", kind, None, grid, name)
    p = Path(spec) / f"{name}.mask.json"
    if not p.is_file():
        raise UsageError(f"no mask for sequence {name}: {p} does not exist", spec,
                         hint="write one with mvbench mask SEQUENCE_FOLDER --out DIR/<sequence>.mask.json")
    return load_mask(p, None)
