"""Benchmark of `mvbench eval --by-views` and `--gt-visible-in` on a 150 000-point evaluation,
against their target (< 20 % more than the same evaluation without them).

Builds (not timed) a Wildtrack-like dataset folder: the test data's Wildtrack calibration and
``--frames`` annotation files of ``--people`` people (5 000 x 30 = 150 000 GT points), each
person boxed in a random subset of the 7 views, the last 10 % the test split; ``--split all``
scores every frame. Predictions: the GT with 10 cm noise, 5 % missed, 5 % false positives (CSV,
metres). Measures, best of ``--repeat``, the whole command:

- plain: `mvbench eval PRED --root ROOT --split all`
- with `--cameras 1,3,5,7 --gt-visible-in 2 --by-views`
each without and with the bootstrap (1 000 resamples). The two commands run in alternating
pairs (the machine's speed drifts by tens of percent between minutes), and the figure is the
median over the pairs of the CPU-time ratio; the best wall times are printed beside it.

Usage: python tools/bench/bench_views.py [--frames 5000] [--people 30] [--repeat 3] [--keep DIR]
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
from benchlib import arguments, timed_command, work_dir

REPO = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get("MVBENCH_TEST_DATA", REPO / "tests" / "data"))


def build(root: Path, n_frames: int, n_people: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    shutil.copytree(DATA / "wildtrack" / "calibrations", root / "calibrations")
    ann = root / "annotations_positions"
    ann.mkdir()
    for f in range(n_frames):
        pos = rng.choice(480 * 1440, n_people, replace=False)
        seen = rng.random((n_people, 7)) < 0.45
        seen[np.arange(n_people), rng.integers(0, 7, n_people)] = True
        recs = [{"personID": int(i), "positionID": int(p),
                 "views": [{"viewNum": v, "xmin": 100, "ymin": 100, "xmax": 160, "ymax": 270} if seen[i, v]
                           else {"viewNum": v, "xmin": -1, "ymin": -1, "xmax": -1, "ymax": -1} for v in range(7)]}
                for i, p in enumerate(pos)]
        (ann / f"{5 * f:08d}.json").write_text(json.dumps(recs))


def predictions(root: Path, out: Path, seed: int = 0) -> int:
    import pandas as pd

    from mvbench.datasets import load_dataset
    rng = np.random.default_rng(seed)
    gt = load_dataset(root).ground_truth("all")
    p = gt[rng.random(len(gt)) > 0.05].copy()
    p["x"] += rng.normal(0, 0.1, len(p))
    p["y"] += rng.normal(0, 0.1, len(p))
    fp = gt.sample(n=int(0.05 * len(gt)), random_state=seed).copy()
    fp["x"] = rng.uniform(-3, 9, len(fp))
    fp["y"] = rng.uniform(-9, 27, len(fp))
    p = pd.concat([p, fp]).sort_values("frame", kind="stable")
    p[["frame", "x", "y"]].to_csv(out, index=False, float_format="%.4f")
    return len(p)


def main(argv=None) -> None:
    a = arguments(__doc__, argv, frames=5000, people=30)
    top, tmp = work_dir(a.keep)
    root, pred = top / "wildtrack_like", top / "pred.csv"
    if not root.is_dir():
        build(root, a.frames, a.people)
        predictions(root, pred)
    n = sum(1 for _ in open(pred)) - 1
    print(f"dataset: {a.frames} frames x {a.people} people, 7 cameras; {n} predictions ({top})")
    base = ["eval", str(pred), "--root", str(root), "--split", "all", "--quiet"]
    views = ["--cameras", "1,3,5,7", "--gt-visible-in", "2", "--by-views"]
    for boot in ("0", "1000"):
        ratios, walls = [], []
        for _ in range(a.repeat):                  # A and B alternate: the machine's drift hits both
            w0, c0, _ = timed_command(base + ["--bootstrap", boot], 1)
            w1, c1, _ = timed_command(base + ["--bootstrap", boot] + views, 1)
            ratios.append(c1 / c0)
            walls.append((w0, w1))
        r = sorted(ratios)[len(ratios) // 2]
        w0, w1 = min(w for w, _ in walls), min(w for _, w in walls)
        print(f"bootstrap {boot:>4}: plain {w0:.3f} s wall (best), with {' '.join(views)} {w1:.3f} s; "
              f"CPU time of the pair, median over {a.repeat} alternating pairs: +{100 * (r - 1):.0f} %   [target < 20 %]")
    print(f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
