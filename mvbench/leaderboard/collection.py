"""Collection boards: one benchmark of many sequences (GMVD), scored by ``mvbench eval PRED --root
COLLECTION`` (docs/eval.md, "Collections").

A board of ``boards.json`` whose ``dataset`` is ``"collection"`` carries a ``collection`` object:
how many sequences its split has, which figure ranks (``macro``: the mean over sequences,
GMVD's published figure; or ``pooled``: the counts summed over every frame) and the accepted
``split_sha256`` (the hash ``mvbench eval`` records of every scored sequence's name and frames).
Its ``gt_sha256`` pins the collection's annotations (``gt.sha256``); both pins are required: a
collection's ground truth and split live in its files, not in mvbench's table of dataset kinds.

A collection result records three figures per method (``metrics``/``counts``/``ci`` pooled,
``macro``/``macro_ci``, one ``sequences`` entry per sequence); :func:`validate_collection`
requires them to agree with each other (each sequence's metrics follow from its counts, the
sequences' counts and frames sum to the pooled ones, the macro is their mean), and the
re-evaluation (:mod:`mvbench.leaderboard.reeval`) compares every one of them with a fresh run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from mvbench.errors import FormatError
from mvbench.leaderboard.records import COUNTS, get_field

#: the ``dataset`` of a collection board
COLLECTION = "collection"
#: figure -> (what it is, the JSON fields of its metrics and CIs)
RANKS = {"macro": ("mean over sequences", "macro", "macro_ci"), "pooled": ("pooled", "metrics", "ci")}


@dataclass(frozen=True)
class CollectionSpec:
    """What a collection board requires beyond a board's radius, modes and ground truth."""

    sequences: int
    rank: str
    split_sha256: tuple[str, ...]

    @property
    def beside(self) -> str:
        """The figure shown beside the ranking one (its MODA)."""
        return "pooled" if self.rank == "macro" else "macro"


def collection_spec(raw: dict, board_id: str, path: Path) -> CollectionSpec | None:
    """The ``collection`` object of a board in boards.json (None for a one-dataset board)."""
    spec, dataset = raw.get("collection"), raw.get("dataset")
    if spec is None and dataset != COLLECTION:
        return None
    if not isinstance(spec, dict):
        raise FormatError(f"board {board_id!r}: dataset {COLLECTION!r} needs a 'collection' object "
                          "(sequences, rank, split_sha256)", path)
    if dataset != COLLECTION:
        raise FormatError(f"board {board_id!r}: a 'collection' object needs dataset {COLLECTION!r}, "
                          f"found {dataset!r}", path)
    n, rank, split = spec.get("sequences"), spec.get("rank", "macro"), spec.get("split_sha256")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise FormatError(f"board {board_id!r}: collection.sequences should be a count >= 1, found {n!r}", path)
    if rank not in RANKS:
        raise FormatError(f"board {board_id!r}: collection.rank should be one of {', '.join(RANKS)}, "
                          f"found {rank!r}", path)
    if not isinstance(split, dict) or not split or not all(isinstance(h, str) for h in split):
        raise FormatError(f"board {board_id!r}: collection.split_sha256 should name the accepted split "
                          "hash(es) (gt.split_sha256 of `mvbench eval --root COLLECTION --json`)", path)
    if not raw.get("gt_sha256"):
        raise FormatError(f"board {board_id!r}: a collection board pins its ground truth (gt_sha256)", path)
    if raw.get("mask") is not None or raw.get("frame_range") is not None:
        raise FormatError(f"board {board_id!r}: a collection board has no mask and no frame_range "
                          "(each sequence has its own frames)", path)
    return CollectionSpec(n, rank, tuple(sorted(split)))


def is_collection(result: dict) -> bool:
    """Whether an eval result was scored on a collection (``settings.collection`` true)."""
    return (result.get("settings") or {}).get("collection") is True


# ---------------------------------------------------------------------------------------------
# the three figures agree
# ---------------------------------------------------------------------------------------------
def validate_collection(result: dict, p: str, path: Path) -> None:
    """Method ``p`` (``methods.<i>``) of a collection result: its ``sequences`` and ``macro``
    present and consistent with each other and with the pooled counts (FormatError naming the field)."""
    from mvbench.evaluation.metrics import METRICS
    from mvbench.leaderboard.derived import TOLERANCE, check_metrics
    from mvbench.leaderboard.text import one_line

    m = get_field(result, p, path, (dict,))
    name, compat = m["name"], result["settings"]["compat"]
    seqs = get_field(result, f"{p}.sequences", path, (list,))
    n = get_field(result, "gt.sequences", path, (int,))
    if len(seqs) != n:
        raise FormatError(f"method {name!r}: {len(seqs)} sequence entries, but gt.sequences is {n}", path)
    total, frames, names = dict.fromkeys(COUNTS, 0), 0, set()
    for j, q in enumerate(seqs):
        at = f"{p}.sequences.{j}"
        seq = one_line(get_field(result, f"{at}.sequence", path, (str,)), f"field '{at}.sequence'", path)
        if seq in names:
            raise FormatError(f"method {name!r}: sequence {seq!r} appears twice", path)
        names.add(seq)
        f = get_field(result, f"{at}.frames", path, (int,))
        cnt = {k: get_field(result, f"{at}.counts.{k}", path, (int,)) for k in COUNTS}
        if f < 0 or min(cnt.values()) < 0 or cnt["TP"] + cnt["FP"] != cnt["N_pred"] or cnt["TP"] + cnt["FN"] != cnt["N_gt"]:
            raise FormatError(f"method {name!r}: sequence {seq}: frames or counts are negative or do not add up "
                              f"(found {f} frames, {cnt})", path)
        met = {k: _metric(result, f"{at}.metrics.{k}", path) for k in METRICS if k in (q.get("metrics") or {})}
        try:
            check_metrics(name, met, cnt, compat, path)
        except FormatError as e:
            detail = e.detail.replace(f"method {name!r}: ", f"method {name!r}: sequence {seq}: ", 1)
            raise FormatError(detail, path, hint=e.hint) from None
        frames += f
        total = {k: total[k] + cnt[k] for k in COUNTS}
    if total != {k: m["counts"][k] for k in COUNTS}:
        raise FormatError(f"method {name!r}: the sequences' counts sum to {total}, the pooled counts are "
                          f"{ {k: m['counts'][k] for k in COUNTS} } (edited by hand?)", path)
    if isinstance(m["frames"], int) and frames != m["frames"]:
        raise FormatError(f"method {name!r}: the sequences' frames sum to {frames}, the method scored "
                          f"{m['frames']}", path)
    get_field(result, f"{p}.macro", path, (dict,))
    for k in METRICS:
        got = _metric(result, f"{p}.macro.{k}", path)
        vals = [q["metrics"].get(k) for q in seqs]
        want = None if any(v is None for v in vals) else sum(vals) / len(vals)
        if (got is None) != (want is None) or (got is not None and abs(got - want) > TOLERANCE):
            raise FormatError(f"method {name!r}: macro.{k} is {_show(got)} but the mean of its sequences "
                              f"gives {_show(want)} (edited by hand?)", path, hint="re-run `mvbench eval --json`")
    _check_ci(get_field(result, f"{p}.macro_ci", path, (dict,), optional=True), f"{p}.macro_ci", path)


def _metric(result: dict, dotted: str, path: Path) -> float | None:
    v = get_field(result, dotted, path)
    if v is not None and (not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v)):
        raise FormatError(f"field '{dotted}' should be a finite number or null, found {v!r:.40}", path)
    return None if v is None else float(v)


def _check_ci(ci: Any, dotted: str, path: Path) -> None:
    for k, v in (ci or {}).items():
        if v == [None, None]:
            continue
        if (not isinstance(v, list) or len(v) != 2 or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              and math.isfinite(x) for x in v) or v[0] > v[1]):
            raise FormatError(f"field '{dotted}.{k}' should be [low, high] with low <= high, found {v!r:.60}", path)


def _show(v) -> str:
    return "null" if v is None else f"{v:.4f}"


# ---------------------------------------------------------------------------------------------
# does a result fit a collection board?
# ---------------------------------------------------------------------------------------------
def kind_mismatch(board, result: dict) -> str | None:
    """Why a result cannot go on ``board`` at all: a collection result on a one-dataset board or
    the other way round (None: both are collections, or neither)."""
    if is_collection(result) and board.collection is None:
        n = (result.get("gt") or {}).get("sequences")
        return (f"a collection result ({n} sequences, scored with --root COLLECTION) goes on a collection board; "
                f"board {board.id!r} scores one dataset ({board.dataset!r})")
    if not is_collection(result) and board.collection is not None:
        ds = (result.get("settings") or {}).get("dataset")
        return (f"scored on one dataset ({ds!r}); board {board.id!r} scores a collection of "
                f"{board.collection.sequences} sequences (mvbench eval PRED --root COLLECTION)")
    return None


def collection_mismatches(board, result: dict, method: dict, frames_seen: dict | None) -> list[str]:
    """Why a collection result's ``method`` does not fit collection ``board`` (empty: it fits)."""
    from mvbench.leaderboard.boards import gt_and_frames_mismatches, short_hash
    from mvbench.leaderboard.records import MODES

    s, gt, spec, why = result["settings"], result.get("gt") or {}, board.collection, []
    if s.get("split") != board.split:
        why.append(f"split is {s.get('split')!r}, the board's is {board.split!r}")
    if gt.get("sequences") != spec.sequences:
        why.append(f"{gt.get('sequences')} sequences scored, the board's split has {spec.sequences}")
    if s.get("compat") not in board.modes:
        why.append(f"mode is {s.get('compat')!r}, the board accepts {', '.join(board.modes)}")
    elif s.get("compat") in MODES and s.get("compat") != "strict":
        if frames_seen is None:
            why.append(f"mode {s.get('compat')!r} scores the predicted frames, and they could not be read to check "
                       "that they are the sequences' split frames (are the prediction file and the collection here?)")
        elif frames_seen.get("outside_split"):
            why.append(f"{frames_seen['outside_split']} predicted frame(s) are not among their sequences' "
                       f"{board.split} frames")
    if abs(float(s.get("radius", -1)) - board.radius_m) > 1e-9:
        why.append(f"radius is {s.get('radius')} m, the board's is {board.radius_m} m")
    if s.get("mask") not in (None, ""):
        why.append(f"scored with mask {s.get('mask')!r}, the board uses no mask")
    if gt.get("split_sha256") not in spec.split_sha256:
        why.append(f"split sha256 {short_hash(gt.get('split_sha256'))} (the sequences' {s.get('split')} frames) is "
                   f"not one the board accepts ({', '.join(short_hash(h) for h in spec.split_sha256)})")
    return why + gt_and_frames_mismatches(board, gt.get("sha256"), method)


def collection_frames(result: dict, m: dict, bases: Sequence[Path]) -> dict | None:
    """{"count", "outside_split"} of method ``m``'s predicted (sequence, frame) pairs on the
    sequences of the split, read as eval reads them (None: the file or the collection is not
    here, or cannot be read): a pyeval/matlab run scores the frames it predicts."""
    import numpy as np

    from mvbench.errors import MvbenchError
    from mvbench.evaluation.collection import CollectionGT, SequenceGT, sequence_tables
    from mvbench.evaluation.files.readers import _convert_frames
    from mvbench.leaderboard.reeval import locate

    s = result["settings"]
    root, pred = locate(str(s.get("root")), bases), locate(m["file"], bases)
    if root is None or pred is None:
        return None
    try:
        from mvbench.datasets.collection import load_collection
        c = load_collection(root)
        split = c.split_frames(s.get("split") or "test")
        cg = CollectionGT(Path(root), s.get("split") or "test", c, [SequenceGT(n, None) for n in split], {})
        layout = {k: s.get(k) for k in ("axes", "unit", "frames", "score_column")}
        layout["origin"] = tuple(s["origin"]) if s.get("origin") else None
        parts, _ = sequence_tables(Path(pred), s.get("format") or "auto", layout, cg, True)
        count = outside = 0
        for name, (raw, lay) in parts.items():
            fr = np.unique(_convert_frames(raw, lay, split[name]))
            count += int(fr.size)
            outside += int((~np.isin(fr, split[name])).sum())
    except MvbenchError:
        return None
    return {"count": count, "outside_split": outside}


# ---------------------------------------------------------------------------------------------
# what a collection board shows
# ---------------------------------------------------------------------------------------------
def figures(method: dict, rank: str) -> tuple[dict, dict, dict]:
    """(ranking metrics, their CIs, the figure beside: {"figure", "MODA", "ci"}) of a verified
    collection method record, for a board ranked by ``rank``."""
    from mvbench.evaluation.metrics import BOARD_METRICS

    own, other = RANKS[rank], RANKS["pooled" if rank == "macro" else "macro"]
    metrics = {k: _float(method[own[1]].get(k)) for k in BOARD_METRICS}
    ci = {k: (float(v[0]), float(v[1])) for k, v in (method.get(own[2]) or {}).items()
          if k in BOARD_METRICS and None not in v}
    oci = (method.get(other[2]) or {}).get("MODA")
    beside = {"figure": other[0], "MODA": _float(method[other[1]].get("MODA")),
              "ci": list(oci) if oci and None not in oci else None}
    return metrics, ci, beside


def _float(v) -> float | None:
    return None if v is None else float(v)


def board_line(b) -> str:
    """The protocol line of a collection board (Markdown; the page drops the backticks)."""
    spec = b.collection
    return (f"Collection split `{b.split}`: {spec.sequences} sequences, {b.frames} frames scored; ranked by the "
            f"{RANKS[spec.rank][0]} (`{RANKS[spec.rank][1]}`), the {RANKS[spec.beside][0]} MODA beside it; "
            f"match radius {b.radius_m:g} m; no mask; modes accepted: {', '.join(b.modes)}.")


def beside_title(b) -> str:
    """The header of the column beside the ranking figure."""
    return f"{'pooled' if b.collection.rank == 'macro' else 'mean'} MODA"


def run_details(e) -> str:
    """What a collection run's line under the board adds: its sequences' MODA (plain text)."""
    seqs = e.run.method.get("sequences") or []
    shown = ", ".join(f"{q['sequence']} {_fmt(q['metrics'].get('MODA'))}" for q in seqs[:12])
    more = f", +{len(seqs) - 12} more" if len(seqs) > 12 else ""
    return f"{len(seqs)} sequences, MODA per sequence: {shown}{more}"


def _fmt(v) -> str:
    return "–" if v is None else f"{v:.1f}"
