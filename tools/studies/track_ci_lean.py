"""How far the tracking bootstrap leans: point estimate against its resamples (a known limitation).

    python tools/studies/track_ci_lean.py TRACKS.csv --root DATASET [--split test] [--resamples 1000] [--seed 0]

Scores a track file against a dataset's GT tracks (ids split at jumps, as `mvbench eval --track`)
and draws the same circular-block resamples as `mvbench eval --track` (default block, shortened
for short splits). For IDF1, HOTA, DetA and AssA it prints the point estimate, the resamples'
mean, the share of resamples above the point and the 95 % percentile interval, with HOTA's
matching re-solved per resample ('exact', the default) and held fixed ('fixed'); and IDF1 with
the full sequence's id assignment held fixed (each frame's IDTP under that assignment, summed with
the resample's weights). A share far above 0.5 means the plain percentile interval sits above the
estimate, which is why mvbench shifts these metrics' intervals by the lean (docs/tracking.md,
"Intervals"; the shifted intervals are what `mvbench eval --track` reports).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tracks")
    ap.add_argument("--root", required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--resamples", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    from mvbench.datasets import load_dataset
    from mvbench.tracking.files import read_tracks
    from mvbench.tracking.eval_files import load_track_gt
    from mvbench.tracking.statistics import (DEFAULT_BLOCK, circular_weights, effective_block, prepare_method,
                                             recomputed_metrics, shifted_ci)

    ds = load_dataset(a.root)
    frames = ds.split(a.split)
    g = load_track_gt(None, a.root, None, a.split, None).tracks      # ids split at impossible jumps
    p = prepare_method(g, read_tracks(a.tracks, "auto", grid=ds.grid), 1.0, frames)
    block = effective_block(DEFAULT_BLOCK, len(frames))
    W = circular_weights(np.random.default_rng(a.seed), len(frames), a.resamples, block)
    point = recomputed_metrics(p, np.ones(len(frames)))
    exact = [recomputed_metrics(p, w) for w in W]
    fixed = [recomputed_metrics(p, w, exact_hota=False) for w in W]
    t = p.table
    idf1_fixed = [100 * 2 * (w @ t["idtp"]) / (w @ t["gt"] + w @ t["pred"]) for w in W]
    print(f"{a.tracks} on {a.root} ({a.split}, {len(frames)} frames), {a.resamples} circular-block resamples of "
          f"{block} frames, seed {a.seed}")
    print(f"{'metric':<34} {'point':>7} {'mean':>7} {'above':>6}  95 % percentile interval -> shifted by the lean")
    rows = [("IDF1 (assignment re-fitted)", [e["IDF1"] for e in exact], point["IDF1"]),
            ("IDF1 (full-sequence assignment)", idf1_fixed, point["IDF1"])]
    for key in ("HOTA", "DetA", "AssA"):
        rows += [(f"{key} (matching re-solved)", [e[key] for e in exact], point[key]),
                 (f"{key} (matching held fixed)", [f[key] for f in fixed], point[key])]
    for name, v, pt in rows:
        v = np.asarray(v, dtype=np.float64)
        lo, hi = np.percentile(v, [2.5, 97.5])
        sl, sh = shifted_ci(v, pt)
        print(f"{name:<34} {pt:7.2f} {v.mean():7.2f} {np.mean(v > pt):6.2f}  [{lo:.2f}, {hi:.2f}] -> [{sl:.2f}, {sh:.2f}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
