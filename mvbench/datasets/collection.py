"""A GMVD collection: a folder of sequences (each a dataset folder with a config.json) and the split
files ``train_datapath.csv`` / ``test_datapath.csv`` that say which frames each sequence gives.

Split-file rows (no header): ``split, path, train_ratio, sample_require``. A row's path is resolved
against the collection root (see :func:`resolve_path`); its frames follow GMVD's rule
(:func:`gmvd_frames`). Sequences are read lazily: listing frames reads a config.json and one folder
listing per sequence; a sequence's annotations are read when its Dataset is first asked for.
"""
from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path, PurePosixPath

from mvbench.errors import DataError, UsageError, shortened
from mvbench.datasets.config import CONFIG_FILE, read_config
from mvbench.datasets.kinds import ANNOTATIONS_DIR
from mvbench.datasets.layout import camera_names, detect_kind

#: an annotation file's frame number: its name's leading digits
_LEADING_DIGITS = re.compile(r"\d+")

#: GMVD's split files, looked for at the collection root
SPLIT_FILES = ("train_datapath.csv", "test_datapath.csv")
#: the split values a row may name
SPLITS = ("train", "test")
#: the folder GMVD's own split files name first (``./GMVD_DATA/DATASETS/...``)
DATA_DIR = "GMVD_DATA"
_HOW = "rows: split, path, train_ratio, sample_require, e.g. test,./GMVD_DATA/DATASETS/scene5/config1/seq1,0,100"


def gmvd_frames(num_frames: int, train_ratio: float, sample_require: int, split: str) -> range:
    """GMVD's frame numbers of a sequence for ``split`` ('train' / 'test'), before keeping only the
    annotated ones: skip = num_frames // sample_require (1 when sample_require is 0, or when the
    division gives 0); train range(0, int(ratio·N), skip), test range(int(ratio·N), N, skip)."""
    skip = max(1, num_frames // sample_require) if sample_require else 1
    cut = int(train_ratio * num_frames)
    return range(0, cut, skip) if split == "train" else range(cut, num_frames, skip)


@dataclass(frozen=True)
class SplitRow:
    """One row of a split file: the sequence's ``name`` (normalised path), its folder and numbers."""

    split: str
    name: str
    folder: Path
    train_ratio: float
    sample_require: int
    file: Path
    line: int


def normalise_path(text: str) -> tuple[str, ...]:
    """A split file's path as components, leading ``./`` removed (``GMVD_DATA`` kept)."""
    parts = [p for p in PurePosixPath(text.strip().replace("\\", "/")).parts if p != "."]
    return tuple(parts)


def resolve_path(root: Path, text: str, file: Path, line: int) -> tuple[str, Path]:
    """(name, folder) of a row's path. The path is relative to the collection root, with or without
    a leading ``./``; a leading ``GMVD_DATA/`` is used when the root holds GMVD_DATA/ and dropped
    when it does not (the root is the GMVD_DATA folder itself). The name never has either."""
    parts = normalise_path(text)
    if not parts or PurePosixPath(text.strip()).is_absolute() or ".." in parts:
        raise DataError(f"path {text.strip()!r} must be relative to the collection root, without '..'", file, line)
    rest = parts[1:] if parts[0] == DATA_DIR and len(parts) > 1 else parts
    candidates = [root.joinpath(*parts)] + ([root.joinpath(*rest)] if rest != parts else [])
    folder = next((c for c in candidates if _is_dir(c)), None)
    if folder is None:
        raise DataError(f"sequence {shortened(text.strip())!r} not found: no folder {shortened(str(candidates[-1]))}",
                        file, line, hint="paths are relative to the collection root; a leading GMVD_DATA/ may be left out")
    return "/".join(rest), folder


def _is_dir(p: Path) -> bool:
    """``p.is_dir()``, False too where the path cannot even be looked up (a name too long, a NUL)."""
    try:
        return p.is_dir()
    except (OSError, ValueError):
        return False


def _row(root: Path, fields: list[str], file: Path, line: int) -> SplitRow:
    if len(fields) != 4:
        raise DataError(f"expected 4 columns (split, path, train_ratio, sample_require), got {len(fields)}", file, line)
    split, path, ratio_s, sample_s = (f.strip() for f in fields)
    if split not in SPLITS:
        raise DataError(f"unknown split {split!r} (expected train or test)", file, line)
    try:
        ratio = float(ratio_s)
    except ValueError:
        ratio = math.nan
    if not 0.0 <= ratio <= 1.0:
        raise DataError(f"train_ratio must be a number in 0..1, got {ratio_s!r}", file, line)
    if not re.fullmatch(r"\d+", sample_s):
        raise DataError(f"sample_require must be a whole number >= 0, got {sample_s!r}", file, line)
    name, folder = resolve_path(root, path, file, line)
    return SplitRow(split, name, folder, ratio, int(sample_s), file, line)


def read_split_file(root: Path, path: Path) -> list[SplitRow]:
    """The rows of one split file (blank lines skipped); one row per sequence."""
    if not path.is_file():
        raise DataError("split file not found", path, hint=_HOW)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(f"unreadable split file: {e}", path) from None
    rows, seen = [], {}
    for i, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        r = _row(root, next(csv.reader([line])), path, i)
        if r.name in seen:
            raise DataError(f"sequence {r.name} is named twice (lines {seen[r.name]} and {i})", path, i)
        seen[r.name] = i
        rows.append(r)
    return rows


class Sequence:
    """One sequence of a collection: ``name`` (e.g. 'DATASETS/scene5/config1/seq1'), its folder,
    the split rows that name it, its frames per split, and its Dataset (read on first use)."""

    def __init__(self, name: str, folder: Path):
        self.name = name
        self.root = folder
        self.rows: dict[str, SplitRow] = {}

    def __repr__(self) -> str:
        return f"Sequence({self.name!r}, train={len(self.train_frames)}, test={len(self.test_frames)})"

    @property
    def scene(self) -> str:
        """'DATASETS/scene5' for 'DATASETS/scene5/config1/seq1'; the whole name when shorter (detect/*)."""
        parts = self.name.split("/")
        return "/".join(parts[:-2]) if len(parts) >= 4 else self.name

    @property
    def config(self) -> str | None:
        """'config1' for 'DATASETS/scene5/config1/seq1'; None for a sequence without a config level."""
        parts = self.name.split("/")
        return parts[-2] if len(parts) >= 4 else None

    @cached_property
    def num_frames(self) -> int:
        """config.json's num_frames (GMVD's frame rule needs it), read by the dataset's own
        config.json reader (:func:`mvbench.datasets.config.read_config`)."""
        cfg = read_config(self.root, detect_kind(self.root))
        if cfg is None:
            raise DataError("no config.json: GMVD's frame rule needs its num_frames", self.root)
        if cfg.num_frames is None:
            raise DataError("num_frames must be a positive integer, got None", self.root / CONFIG_FILE,
                            hint="GMVD's frame rule needs it")
        return cfg.num_frames

    @cached_property
    def annotated(self) -> tuple[int, ...]:
        """Frame numbers with an annotation file, sorted (the name's leading digits, as the
        Dataset reads them)."""
        d = self.root / ANNOTATIONS_DIR
        if not d.is_dir():
            raise DataError("no annotations_positions/ folder", self.root)
        leading = _LEADING_DIGITS.match
        return tuple(sorted({int(m.group()) for m in (leading(n) for n in os.listdir(d) if n.endswith(".json")) if m}))

    def frames(self, split: str) -> list[int]:
        """The sequence's frames of 'train' / 'test' by GMVD's rule (its row for that split), kept
        where an annotation file exists; [] when no row names it for that split."""
        r = self.rows.get(split)
        if r is None:
            return []
        chosen = gmvd_frames(self.num_frames, r.train_ratio, r.sample_require, split)    # a range: O(1) membership
        return [f for f in self.annotated if f in chosen]

    @property
    def train_frames(self) -> list[int]:
        return self.frames("train")

    @property
    def test_frames(self) -> list[int]:
        return self.frames("test")

    @property
    def cameras(self) -> list[str]:
        """Camera names (calibrations/extrinsic), without reading the calibrations."""
        return camera_names(self.root)

    @cached_property
    def dataset(self):
        """The sequence's Dataset (its grid and cameras from its config.json), read once."""
        from mvbench.datasets.dataset import load_dataset
        return load_dataset(self.root)


class Collection:
    """A benchmark of sequences: ``sequences`` in split-file order, each once."""

    def __init__(self, root: Path, split_files: list[Path], sequences: list[Sequence]):
        self.root = root
        self.split_files = split_files
        self.sequences = sequences

    def __repr__(self) -> str:
        return f"Collection({str(self.root)!r}, sequences={len(self.sequences)})"

    def sequence(self, name: str) -> Sequence:
        for s in self.sequences:
            if s.name == name:
                return s
        raise UsageError(f"no sequence {name!r} in this collection", self.root)

    def split_frames(self, split: str) -> dict[str, list[int]]:
        """sequence name -> its frames of 'train' / 'test' / 'all' (sequences with none left out)."""
        splits = _splits(split)
        out = {}
        for s in self.sequences:
            fr = sorted(set().union(*(s.frames(p) for p in splits)))
            if fr:
                out[s.name] = fr
        return out

    def ground_truth(self, split: str = "test") -> "pd.DataFrame":
        """DataFrame[sequence, frame, x, y, id]: each sequence's ground truth (metres, in its own
        world frame) on its frames of ``split``, sequences in collection order."""
        import pandas as pd
        parts = []
        for name, frames in self.split_frames(split).items():
            gt = self.sequence(name).dataset.ground_truth(frames)
            gt.insert(0, "sequence", name)
            parts.append(gt)
        if not parts:
            return pd.DataFrame({"sequence": pd.Series(dtype=object), "frame": pd.Series(dtype="int64"),
                                 "x": pd.Series(dtype=float), "y": pd.Series(dtype=float), "id": pd.Series(dtype="int64")})
        return pd.concat(parts, ignore_index=True)


@dataclass(frozen=True)
class SequenceTruth:
    """What scoring needs of one sequence: its kind, grid, ground-truth columns (frame, x, y, id;
    metres) on the frames asked for, and the sha256 of its annotation files."""

    kind: str
    grid: object
    columns: dict
    sha256: str
    views: object = None            # with cameras: per GT row, how many of them have its box
    cameras: list | None = None     # with cameras: the listed Camera objects


def _truth_of(root: Path, frames, cameras=None) -> SequenceTruth:
    """``cameras``: None, '' (every camera) or a --cameras list of this sequence's."""
    from mvbench.datasets.cameras import parse_camera_list
    from mvbench.datasets.dataset import load_dataset
    from mvbench.errors import UsageError

    ds = load_dataset(root)
    t = SequenceTruth(ds.kind, ds.grid, ds.ground_truth_columns(frames), ds.annotations_sha256)
    if cameras is not None:
        names = [c.name for c in ds.cameras]
        try:
            idx = parse_camera_list(cameras, names) if cameras else tuple(range(len(names)))
        except UsageError as e:
            raise sequence_error(e, None, root) from None
        t = SequenceTruth(t.kind, t.grid, t.columns, t.sha256, ds.view_counts(frames, idx),
                          [ds.cameras[i] for i in idx])
    return t


def _truth_or_error(args):
    """A worker's result: the truth, or the error's class and fields (re-raised as it was)."""
    from mvbench.errors import MvbenchError
    try:
        return _truth_of(*args)
    except MvbenchError as e:
        return (type(e), e.detail, e.path, e.line, e.hint)


def _import_readers() -> None:
    """What each reader imports on its first sequence, imported once here before forking (else
    every forked process, and this one when it takes its turns, imports it again)."""
    from mvbench.datasets import annotation_decoder, cache, cameras, dataset  # noqa: F401


#: Collections of at least this many sequences are read by a process per core
PARALLEL_FROM = 8


def read_truths(c: "Collection", frames: dict[str, object], cameras=None,
                meanwhile=None) -> dict[str, SequenceTruth]:
    """Each named sequence's :class:`SequenceTruth` on ``frames[name]`` (a list, or 'all'), in
    the collection's order; ``cameras`` ('' = every camera, or a --cameras list) adds each
    person's count of listed cameras with a box. Sequences are independent, so a large
    collection is read by forked processes, one per core, taking the sequences in turn (what a
    53-sequence, 6 000-file collection spends its time on: parsing JSON); errors come back as
    they were raised, the first sequence's first. ``meanwhile`` (no arguments, raising nothing)
    runs in this process while forked ones read (the caller's imports, say; read in this
    process, there is no while, and it does not run)."""
    from mvbench.datasets.forked import map_shares

    jobs = [(c.sequence(n).root, f, cameras) for n, f in frames.items()]
    out = None
    if len(jobs) >= PARALLEL_FROM:
        _import_readers()   # a sequence's cost: its frames (all of them: a guess of 1 000)
        out = map_shares(_truth_or_error, jobs, [len(f) if isinstance(f, list) else 1000 for f in frames.values()],
                         meanwhile)
    if out is None:
        return {n: _truth_of(*j) for n, j in zip(frames, jobs)}
    for r in out:
        if isinstance(r, tuple):
            cls, detail, path, line, hint = r
            raise cls(detail, path, line, hint)
    return dict(zip(frames, out))


def check_camera_list(c: "Collection", names: list[str], spec) -> None:
    """--cameras on a collection: numbers only where every sequence has the same cameras (the
    numbers would name other cameras elsewhere); names must then be in each sequence (checked
    when each is read)."""
    check_numbers_on_one_rig([tuple(c.sequence(n).cameras) for n in names], spec, c.root)


def check_numbers_on_one_rig(rigs: list[tuple], spec, root=None) -> None:
    """UsageError when ``spec`` gives cameras by number and ``rigs`` (camera names of each
    sequence) are not all the same rig."""
    if not spec or not all(s.strip().isdigit() for s in str(spec).split(",")):
        return
    if len(set(rigs)) > 1:
        raise UsageError(f"--cameras {spec}: the sequences have {len(set(rigs))} different rigs, so camera numbers "
                         "name different cameras in each", root,
                         hint="give the cameras by names present in every sequence")


def sequence_error(e, name: str | None, root=None):
    """Error ``e`` raised while handling one sequence, as the same kind of error naming the
    sequence (``name``; once) and, when given, its folder ``root`` instead of ``e``'s path."""
    detail = e.detail if not name or f"sequence {name}" in e.detail else f"sequence {name}: {e.detail}"
    return type(e)(detail, e.path if root is None else root, e.line if root is None else None, e.hint)


def _splits(split: str) -> tuple[str, ...]:
    if split == "all":
        return SPLITS
    if split not in SPLITS:
        raise UsageError(f"unknown split {split!r}: a collection has 'train', 'test' or 'all'")
    return (split,)


def looks_like_collection(root) -> bool:
    """A folder with a split file at its root, or a DATASETS/ (or GMVD_DATA/) folder and no
    annotations_positions/ of its own."""
    root = Path(root)
    if any((root / f).is_file() for f in SPLIT_FILES):
        return True
    return not (root / ANNOTATIONS_DIR).is_dir() and any((root / d).is_dir() for d in ("DATASETS", DATA_DIR))


def load_collection(root, split_files=None) -> Collection:
    """The collection at ``root``: its split files (default: train_datapath.csv and/or
    test_datapath.csv at the root; paths in them are relative to the root) and their sequences."""
    root = Path(root)
    if not root.is_dir():
        raise DataError("collection folder not found", root)
    if split_files:
        files = [Path(f) for f in split_files]
    else:
        files = [root / f for f in SPLIT_FILES if (root / f).is_file()]
        if not files:
            raise DataError("no split files: add train_datapath.csv and/or test_datapath.csv at the collection root "
                            "(or name them with --split-file)", root, hint=_HOW)
    by_name: dict[str, Sequence] = {}
    for f in files:
        for r in read_split_file(root, f):
            s = by_name.setdefault(r.name, Sequence(r.name, r.folder))
            if r.split in s.rows:
                o = s.rows[r.split]
                raise DataError(f"sequence {r.name} is named for {r.split} twice (also {o.file}:{o.line})", f, r.line)
            s.rows[r.split] = r
    return Collection(root, files, list(by_name.values()))


def collection_summary(c: Collection) -> dict:
    """What `mvbench info` prints for a collection: split files, scenes > configs > sequences with
    cameras and frames per split (reads config.json files and folder listings, no annotations)."""
    seqs = [{"name": s.name, "scene": s.scene, "config": s.config, "cameras": len(s.cameras),
             "num_frames": s.num_frames,
             "frames": {p: len(s.frames(p)) for p in SPLITS},
             "rows": {p: {"train_ratio": r.train_ratio, "sample_require": r.sample_require, "file": str(r.file),
                          "line": r.line} for p, r in s.rows.items()}} for s in c.sequences]
    scenes: dict[str, dict] = {}
    for q in seqs:
        sc = scenes.setdefault(q["scene"], {"name": q["scene"], "configs": {}})
        sc["configs"].setdefault(q["config"], []).append(q["name"])
    return {"root": str(c.root), "collection": True, "split_files": [str(f) for f in c.split_files],
            "scenes": [{"name": sc["name"], "configs": [{"name": k, "sequences": v} for k, v in sc["configs"].items()]}
                       for sc in scenes.values()],
            "sequences": seqs,
            "frames": {p: sum(q["frames"][p] for q in seqs) for p in SPLITS}}
