"""Benchmark of `mvbench eval --by-views` and `--gt-visible-in` on a 150 000-point evaluation,
against their target (< 20 % more than the same evaluation without them).

Builds (not timed) a Wildtrack-like dataset folder: the test data's Wildtrack calibration and
``--frames`` annotation files of ``--people`` people (5 000 x 30 = 150 000 GT points), each
person boxed in a random subset of the 7 views, the last 10 % the test split; ``--split all``
scores every frame. Predictions: the GT with 10 cm noise, 5 % missed, 5 % false positives (CSV,
metres). Measures, best of ``--repeat``, the whole command:

- plain: `mvbench eval PRED --root ROOT --split all`
- with `--cameras 1,3,5,7 --gt-visible-in 2 --by-views`
each without and with the bootstrap (1 000 resamples), and prints the ratio.

Usage: python tools/bench/bench_views.py [--frames 5000] [--people 30] [--repeat 3] [--keep DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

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


def best(args: list[str], repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "mvbench", *args], capture_output=True, text=True)
        ts.append(time.perf_counter() - t)
        if r.returncode != 0:
            raise SystemExit(f"mvbench {' '.join(args)} failed:\n{r.stderr}")
    return min(ts)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=5000)
    ap.add_argument("--people", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None, help="build here and keep it (reused if there)")
    a = ap.parse_args(argv)
    tmp = None if a.keep else tempfile.TemporaryDirectory()
    top = a.keep or Path(tmp.name)
    root, pred = top / "wildtrack_like", top / "pred.csv"
    if not root.is_dir():
        build(root, a.frames, a.people)
        predictions(root, pred)
    n = sum(1 for _ in open(pred)) - 1
    print(f"dataset: {a.frames} frames x {a.people} people, 7 cameras; {n} predictions ({top})")
    base = ["eval", str(pred), "--root", str(root), "--split", "all", "--quiet"]
    views = ["--cameras", "1,3,5,7", "--gt-visible-in", "2", "--by-views"]
    for boot in ("0", "1000"):
        t0 = best(base + ["--bootstrap", boot], a.repeat)
        t1 = best(base + ["--bootstrap", boot] + views, a.repeat)
        print(f"bootstrap {boot:>4}: plain {t0:.3f} s, with {' '.join(views)} {t1:.3f} s: "
              f"+{100 * (t1 / t0 - 1):.0f} %   [target < 20 %]")
    print(f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
