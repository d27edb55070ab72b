"""The one table of dataset kinds: what a kind's folder looks like, its units, grid and splits.

Every fact about a kind lives in a :class:`DatasetKind` entry of :data:`KINDS`; code asks the
registry instead of testing kind strings::

    from mvbench.datasets.kinds import get_kind, kind_names
    k = get_kind("wildtrack+")      # UsageError listing the valid names when unknown
    k.base                          # 'wildtrack' (the kind without '+')
    k.plus                          # True: outside-the-area annotations expected
    k.grid                          # the real release's GroundGrid (a folder's config.json or
                                    # synth marker gives its own: Dataset.grid)
    k.needs_config                  # True: a layout family whose every folder has a config.json
    k.tvec_unit                     # metres per file unit of extrinsic tvec (Wildtrack cm: 0.01)
    k.config_x_axis                 # config.json's grid_shape [R, C]: 0 = R counts X cells (Wildtrack), 1 = C
    k.annotation_name(5)            # '00000005.json'
    k.image_name(5, ".png")         # '00000005.png'
    k.outside_name(5)               # '00000005_all.json' (Wildtrack+, cm) / '00005_outside.json'
    k.outside_unit                  # metres per file unit of outside world points
    k.outside_point_keys            # the (pixel, world) key pairs its outside files carry
    k.test_range                    # (1800, 1995): the field's test split of the real set
    click.Choice(kind_names())      # the --kind choices of every command

A kind is a layout family, not a fixed grid: a folder's config.json gives its grid, camera count,
image size and frames (:mod:`mvbench.datasets.config`); the kind gives the conventions of its files.
Adding one (docs/architecture.md, "Add a layout family") is one entry here (or ``register_kind``)
plus, if its files differ, its reader.
Outside-the-area files are written in each dataset's own layout, as MvCHM's loaders read them:
Wildtrack+ ``<frame>_all.json`` with ``standing_point_2d`` / ``standing_point_world`` in cm,
MultiviewX+ ``<frame>_outside.json`` with both key spellings in metres. The reader accepts both
suffixes on every kind (``OUTSIDE_SUFFIXES``: the unit follows the suffix).
Outside records are built by :mod:`mvbench.datasets.outside_files` (``mvbench synth`` and
``annotate-outside`` write through it).
"""
from __future__ import annotations

from dataclasses import dataclass

from mvbench.errors import UsageError
from mvbench.grid import MULTIVIEWX_GRID, WILDTRACK_GRID, GroundGrid

#: every outside-annotation file suffix the reader accepts, with the metres per file unit of its
#: world points (``_all.json``: Wildtrack+'s centimetres; ``_outside.json``: metres)
OUTSIDE_SUFFIXES = {"_all.json": 0.01, "_outside.json": 1.0}
#: the dataset's per-frame annotation files and the outside-the-area files beside them
ANNOTATIONS_DIR = "annotations_positions"
OUTSIDE_DIR = "annotations_positions_outside"


def outside_suffix_of(name: str) -> str | None:
    """The OUTSIDE_SUFFIXES entry a file name ends with (None: not an outside file)."""
    return next((s for s in OUTSIDE_SUFFIXES if str(name).endswith(s)), None)


@dataclass(frozen=True)
class DatasetKind:
    """One dataset kind (a layout on disk plus its conventions). Units: metres unless named."""

    name: str
    base: str
    plus: bool
    #: regular expression every camera name (extr_<name>.xml) matches, e.g. CVLab1, Camera3
    camera_pattern: str
    #: zero-padding of annotation / image / outside file stems (frame numbers)
    annotation_digits: int
    image_digits: int
    outside_digits: int
    #: metres per file unit of extrinsic tvec (Wildtrack writes centimetres)
    tvec_unit: float
    #: how extrinsics are written: 'bare' text nodes (Wildtrack) or 'matrix' opencv-matrix nodes
    extrinsic_style: str
    #: the intrinsics folder the field reads by default, and the folders a writer fills
    default_intrinsics: str
    intrinsic_dirs: tuple[str, ...]
    #: the grid of the real release (a folder with a config.json or a synth marker has its own)
    grid: GroundGrid
    #: the annotated frames of the real dataset (for --gt files without data on disk)
    canonical_frames: tuple[int, ...]
    #: fraction of frames (from the start) in the train split; the rest is test
    train_fraction: float
    #: outside-the-area annotation file suffix written for this kind (its unit: OUTSIDE_SUFFIXES)
    outside_suffix: str
    #: (standing-point pixel key, world-point key) pairs each written outsider carries
    outside_point_keys: tuple[tuple[str, str], ...]
    #: image number = frame + image_offset for the real release
    image_offset: int
    #: folder names people use for it (for --dataset NAME)
    folder_names: tuple[str, ...]
    #: other spellings of the name seen in results files (the leaderboard reads them)
    name_aliases: tuple[str, ...]
    #: whether the release writes annotation records with sorted keys (Wildtrack does), and the
    #: image format of its frames (what a writer of the layout uses by default)
    sort_annotation_keys: bool
    image_format: str
    #: frames per second of the annotated frames (Wildtrack 10, MultiviewX 2): the tracker's
    #: default rate and the speed limit of the GT jump split (mvbench.tracking.gt)
    frame_rate: float
    #: config.json (GMVD's per-folder rig file): the entry of its grid_shape [R, C] that counts
    #: cells along world X (positionID x = pos % that entry; GMVD's Wildtrack loader reads R, its
    #: MultiviewX-type loader, used for every GMVD sequence, reads C), and the unit the numbers
    #: decide nothing about settles on (GMVD writes Wildtrack in cm, every other layout in metres)
    config_x_axis: int = 1
    config_unit: str = "m"
    #: a layout family without a released set of its own: every folder carries a config.json (its
    #: grid, cameras, frames); ``grid`` is then only what a command given the kind's name without a
    #: folder uses (e.g. ``--dataset NAME`` for a detection file in cells)
    needs_config: bool = False

    def annotation_name(self, frame: int) -> str:
        return f"{int(frame):0{self.annotation_digits}d}.json"

    def image_name(self, frame: int, ext: str = ".png") -> str:
        return f"{int(frame) + self.image_offset:0{self.image_digits}d}{ext}"

    @property
    def outside_unit(self) -> float:
        """Metres per file unit of the world points in this kind's outside files (Wildtrack+ cm: 0.01)."""
        return OUTSIDE_SUFFIXES[self.outside_suffix]

    def outside_name(self, frame: int) -> str:
        return f"{int(frame):0{self.outside_digits}d}{self.outside_suffix}"

    @property
    def frame_step(self) -> int:
        """Frame numbers between two annotated frames of the real dataset (Wildtrack 5, MultiviewX 1)."""
        return self.canonical_frames[1] - self.canonical_frames[0]

    @property
    def test_range(self) -> tuple[int, int]:
        """(first, last) frame of the test split of the real dataset."""
        frames = self.canonical_frames
        test = frames[int(self.train_fraction * len(frames)):]
        return (test[0], test[-1])


def _pair(base: DatasetKind) -> tuple[DatasetKind, DatasetKind]:
    from dataclasses import replace
    plus_aliases = (base.name + "_plus", base.name + "-plus")
    return base, replace(base, name=base.name + "+", plus=True, name_aliases=plus_aliases)


_WILDTRACK = DatasetKind(
    name="wildtrack", base="wildtrack", plus=False, camera_pattern=r"(CVLab|IDIAP)\d+$",
    annotation_digits=8, image_digits=8, outside_digits=8, tvec_unit=0.01, extrinsic_style="bare",
    default_intrinsics="intrinsic_zero", intrinsic_dirs=("intrinsic_zero", "intrinsic_original"),
    grid=WILDTRACK_GRID, canonical_frames=tuple(range(0, 2000, 5)), train_fraction=0.9,
    outside_suffix="_all.json", image_offset=0,
    # MvCHM's Wildtrack loader reads only these two (its world-to-grid conversion takes cm)
    outside_point_keys=(("standing_point_2d", "standing_point_world"),),
    folder_names=("wildtrack", "Wildtrack", "Wildtrack_dataset", "WILDTRACK", "Wildtrack_dataset_full"),
    name_aliases=("wild-track", "wildtrack-dataset"),
    sort_annotation_keys=True, image_format="png", frame_rate=10.0,
    config_x_axis=0, config_unit="cm")

_MULTIVIEWX = DatasetKind(
    name="multiviewx", base="multiviewx", plus=False, camera_pattern=r"Camera\d+$",
    annotation_digits=5, image_digits=4, outside_digits=5, tvec_unit=1.0, extrinsic_style="matrix",
    default_intrinsics="intrinsic", intrinsic_dirs=("intrinsic",),
    grid=MULTIVIEWX_GRID, canonical_frames=tuple(range(400)), train_fraction=0.9,
    outside_suffix="_outside.json", image_offset=0,
    # the MultiviewX+ sample spells them 2d/3d; MvCHM's loader reads standing_point_2d
    outside_point_keys=(("2d", "3d"), ("standing_point_2d", "standing_point_world")),
    folder_names=("multiviewx", "MultiviewX", "MultiviewX_dataset", "MULTIVIEWX"),
    name_aliases=("multiview-x",),
    sort_annotation_keys=False, image_format="jpg", frame_rate=2.0,
    config_x_axis=1, config_unit="m")

#: name -> DatasetKind, in the order help texts list them
KINDS: dict[str, DatasetKind] = {k.name: k for k in (*_pair(_WILDTRACK), *_pair(_MULTIVIEWX))}


def register_kind(base: DatasetKind) -> tuple[DatasetKind, DatasetKind]:
    """Add a base kind and its '+' variant to :data:`KINDS` (what an entry written in this file
    does; docs/architecture.md, "Add a layout family"). Its ``camera_pattern`` must tell its
    folders from the other kinds' (that is how a folder's kind is detected)."""
    if base.plus or base.name != base.base:
        raise ValueError("register the base kind (plus=False, base == name); its '+' variant comes with it")
    pair = _pair(base)
    clash = [k.name for k in pair if k.name in KINDS]
    if clash:
        raise ValueError(f"dataset kind {clash[0]!r} is already registered")
    KINDS.update({k.name: k for k in pair})
    return pair


def unregister_kind(name: str) -> None:
    """Remove a kind added by :func:`register_kind` (and its '+' variant)."""
    k = get_kind(name)
    for n in (k.base, k.base + "+"):
        KINDS.pop(n, None)


def dataset_aliases() -> dict[str, str]:
    """Lower-case spellings of dataset names seen in the wild -> kind name ('Wildtrack_dataset' ->
    'wildtrack', 'wildtrack_plus' -> 'wildtrack+'): names, aliases, and a base kind's folder names."""
    out: dict[str, str] = {}
    for k in KINDS.values():
        spellings = (k.name, *k.name_aliases) + (() if k.plus else k.folder_names)
        out.update({n.lower(): k.name for n in spellings})
    return out


def kind_names() -> list[str]:
    """The valid kind names ('wildtrack', 'wildtrack+', 'multiviewx', 'multiviewx+')."""
    return list(KINDS)


def get_kind(name) -> DatasetKind:
    """The registry entry of ``name`` (case-insensitive; a DatasetKind passes through)."""
    if isinstance(name, DatasetKind):
        return name
    k = KINDS.get(str(name).lower())
    if k is None:
        raise UsageError(f"unknown dataset kind {name!r}", hint="use one of " + ", ".join(KINDS))
    return k


def base_kinds() -> list[DatasetKind]:
    """One entry per base kind (without '+')."""
    return [k for k in KINDS.values() if not k.plus]


def grid_for(kind: str) -> GroundGrid:
    """The standard grid of a dataset kind ('wildtrack', 'wildtrack+', 'multiviewx', ...)."""
    return get_kind(kind).grid
