"""The bootstrap's default block length: how many annotated frames a GT track lasts.

    python tools/studies/track_block.py [--data DIR]

For Wildtrack and MultiviewX (all annotated frames, Wildtrack ids split at jumps as the
evaluation does, and the test split alone) prints the distribution of GT track lengths in
annotated frames (per id: frames between its first and last appearance, in annotated-frame
steps) and the share of GT rows whose track lasts at least B frames, for the candidate blocks.
docs/tracking.md (Statistics) quotes its output.
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np


def lengths(gt, frames) -> np.ndarray:
    """Per id: annotated frames from its first to its last appearance (inclusive)."""
    pos = np.searchsorted(frames, gt["frame"].to_numpy())
    ids = gt["id"].to_numpy()
    out = []
    for i in np.unique(ids):
        p = pos[ids == i]
        out.append(int(p.max() - p.min() + 1))
    return np.asarray(out)


def report(name, gt, frames, blocks=(3, 5, 8, 10, 15, 20)) -> None:
    n = lengths(gt, frames)
    rows = np.bincount(np.searchsorted(np.unique(gt["id"]), gt["id"]))   # rows per id
    q = np.percentile(n, [10, 25, 50, 75, 90])
    print(f"{name}: {len(frames)} frames, {n.size} ids, track length (annotated frames) "
          f"p10 {q[0]:.0f}, p25 {q[1]:.0f}, median {q[2]:.0f}, p75 {q[3]:.0f}, p90 {q[4]:.0f}, "
          f"row-weighted median {np.median(np.repeat(n, rows)):.0f}")
    for b in blocks:
        print(f"  block {b:2d}: {100 * rows[n >= b].sum() / rows.sum():5.1f} % of GT rows on tracks lasting >= {b} frames")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.environ.get("MVBENCH_TEST_DATA", str(Path(__file__).resolve().parents[2] / "tests" / "data")))
    a = ap.parse_args(argv)
    from mvbench.datasets import load_dataset
    from mvbench.tracking.eval_files import load_track_gt

    for kind, folder in (("wildtrack", "wildtrack"), ("multiviewx", "multiviewx")):
        root = Path(a.data) / folder
        if not root.exists():
            print(f"{kind}: {root} not found, skipped")
            continue
        ds = load_dataset(root, kind=kind)
        for split in ("all", "test"):
            gt = load_track_gt(kind, root, None, split, None).tracks      # ids split at impossible jumps
            report(f"{kind} {split}", gt, np.asarray(ds.split(split)))


if __name__ == "__main__":
    main()
