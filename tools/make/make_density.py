"""Make a ground-plane density for `mvbench synth --density` from a dataset's TRAIN annotations.

    # Wildtrack: the train split (frames 0..1795) of a dataset folder
    python tools/make/make_density.py $MVBENCH_DATA/wildtrack --out annotations/wildtrack.density.json
    # MultiviewX: the release's positions as MVDet's gt.txt (frame gx gy, 2.5 cm cells), train frames
    python tools/make/make_density.py --gt $MVBENCH_DATA/predictions/mvdet_multiviewx_early/gt.txt \
        --dataset multiviewx --frames 0:359 --out annotations/multiviewx.density.json

Writes ``<name>.density.json`` + ``<name>.density.npy`` (see mvbench/synth/density.py): the probability
map, the exact command (paths under $MVBENCH_DATA written as ``$MVBENCH_DATA/...``), the SHA-256
of every input and how many positions went in. Only train frames are read unless ``--split test``
asks for the test split's instead (for synthetic crowds placed like that split's: the file then
says ``use_test_labels: true``, and ``mvbench synth`` warns and records it). Same inputs, same
file (no timestamps).
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from mvbench.datasets.kinds import get_kind
from mvbench.datasets.layout import standard_split
from mvbench.errors import MvbenchError, UsageError
from mvbench.grid import GroundGrid
from mvbench.synth.density import Density, occupancy_density, save_density


def as_user_has_it(path) -> str:
    """A path as recorded in shipped files: ``$MVBENCH_DATA/<rel>`` when under $MVBENCH_DATA."""
    data = os.environ.get("MVBENCH_DATA")
    p = Path(path).resolve()
    if data:
        try:
            return "$MVBENCH_DATA/" + p.relative_to(Path(data).resolve()).as_posix()
        except ValueError:
            pass
    return Path(path).as_posix()


def _quote(arg: str) -> str:
    """Shell quoting that leaves a leading $MVBENCH_DATA expandable."""
    head = "$MVBENCH_DATA/"
    if arg.startswith(head):
        rest = shlex.quote(arg[len(head):])
        return head + rest if not rest.startswith("'") else f'"{arg}"'
    return shlex.quote(arg)


def density_grid(area: GroundGrid, cell: float, name: str) -> GroundGrid:
    """A grid of ``cell`` metres over the same extent as ``area``."""
    x0, x1, y0, y1 = area.extent
    return GroundGrid((x0, y0), cell, (int(round((x1 - x0) / cell)), int(round((y1 - y0) / cell))), f"{name}@{cell:g}m")


def positions_of_folder(root: Path, split: str = "train"):
    """Positions (N, 2) m of ``split`` of a dataset folder, its kind name and input provenance."""
    from mvbench.datasets import load_dataset
    from mvbench.masks.generate import _annotation_file, combined_hash
    ds = load_dataset(root)
    frames = ds.split(split)
    gt = ds.ground_truth(frames)
    files = [_annotation_file(ds, f) for f in frames]
    inputs = {"annotations": {"folder": as_user_has_it(root), "split": split, "frames": [frames[0], frames[-1]],
                              "files": len(files), "sha256_of_file_hashes": combined_hash(files)}}
    return gt[["x", "y"]].to_numpy(), get_kind(ds.kind).base, inputs


def positions_of_gt(path: Path, dataset: str, frames: str, split: str = "train"):
    """Positions (N, 2) m of a field-format gt.txt (frame gx gy) in ``frames`` 'a:b' (inclusive),
    which must lie in ``split``."""
    from mvbench.evaluation.files.readers import read_detections
    from mvbench.fileio import sha256_file
    kind = get_kind(dataset)
    try:
        a, b = (int(v) for v in frames.split(":"))
    except ValueError:
        raise UsageError(f"--frames must be FIRST:LAST, got {frames!r}") from None
    allowed = standard_split(kind.name, None, split)
    if not (allowed[0] <= a <= b <= allowed[-1]):
        raise UsageError(f"--frames {frames}: only {split} frames ({allowed[0]}..{allowed[-1]}) may be read")
    df = read_detections(path, grid=kind.grid)
    df = df[(df["frame"] >= a) & (df["frame"] <= b)]
    inputs = {"gt": {"file": as_user_has_it(path), "sha256": sha256_file(path), "layout": "frame gx gy (2.5 cm cells)",
                     "split": split, "frames": [a, b], "frames_present": int(df["frame"].nunique())}}
    return df[["x", "y"]].to_numpy(), kind.base, inputs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root", nargs="?", help="dataset folder (its train split is read)")
    ap.add_argument("--gt", help="a gt.txt (frame gx gy) instead of a folder; needs --dataset and --frames")
    ap.add_argument("--dataset", help="kind of --gt (wildtrack, multiviewx)")
    ap.add_argument("--frames", help="frames of --gt (in --split), FIRST:LAST inclusive")
    ap.add_argument("--split", choices=("train", "test"), default="train",
                    help="the split whose positions make the map (test: recorded as use_test_labels)")
    ap.add_argument("--cell", type=float, default=0.2, help="cell of the map (m)")
    ap.add_argument("--sigma", type=float, default=0.4, help="Gaussian smoothing (m)")
    ap.add_argument("--floor", type=float, default=0.01, help="fraction of uniform mass mixed in")
    ap.add_argument("--out", required=True, help="<name>.density.json")
    ap.add_argument("--force", action="store_true")
    args = ap.parse_args(argv)
    try:
        if (args.root is None) == (args.gt is None):
            raise UsageError("give a dataset folder or --gt FILE (one of them)")
        if args.gt:
            if not (args.dataset and args.frames):
                raise UsageError("--gt needs --dataset and --frames")
            xy, base, inputs = positions_of_gt(Path(args.gt), args.dataset, args.frames, args.split)
        else:
            xy, base, inputs = positions_of_folder(Path(args.root), args.split)
        if not args.cell > 0:
            raise UsageError(f"--cell must be > 0, got {args.cell}")
        grid = density_grid(get_kind(base).grid, args.cell, base)
        prob = occupancy_density(xy, grid, args.sigma, args.floor)
        on = grid.contains(xy)
        argv_rec = [as_user_has_it(a) if Path(a).exists() and a not in ("-",) else a for a in (argv or sys.argv[1:])]
        meta = {"dataset": base, "method": f"{args.split}-position occupancy, Gaussian-smoothed, with a uniform floor",
                "parameters": {"cell_m": args.cell, "sigma_m": args.sigma, "floor": args.floor},
                "command": " ".join(["python tools/make/make_density.py", *map(_quote, argv_rec)]),
                "inputs": inputs, "positions": int(len(xy)), "positions_on_grid": int(on.sum()),
                "use_test_labels": args.split == "test"}
        p = save_density(args.out, Density(base, grid, prob), meta, force=args.force)
    except MvbenchError as e:
        print(f"make_density: error: {e}", file=sys.stderr)
        return 2
    if args.split == "test":
        print("make_density: warning: made from TEST labels (use_test_labels: true in the file); a synthetic set "
              "made with it must not train or tune a method scored on that test split", file=sys.stderr)
    print(f"wrote {p}: {len(xy)} {args.split} positions on a {grid.nx} x {grid.ny} map of {args.cell:g} m cells")
    return 0


if __name__ == "__main__":
    sys.exit(main())
