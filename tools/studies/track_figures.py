"""Reference-tracker figures for docs/tracking.md: Wildtrack test split, radius 1 m.

    python tools/studies/track_figures.py [DATA]     (DATA: the folder holding wildtrack/ and predictions/)

Rows: MVDet's released test-demo.txt, MvCHM's released all_res.txt, mvbench's MvCHM baseline
predictions (leaderboard/predictions/), and the GT positions with
seeded noise / misses / false positives (seed 0), each through `mvbench.tracking.tracker.track`.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

import mvbench
from mvbench.tracking.metrics import track_metrics
from mvbench.tracking.tracker import track

KEYS = ["MOTA", "MOTP", "IDF1", "IDP", "IDR", "IDSW", "Frag", "MT", "PT", "ML", "HOTA", "DetA", "AssA", "LocA",
        "MODA", "MODP"]
REPO = Path(__file__).resolve().parents[2]
LEVELS = [(0.0, 0.0, 0), (0.1, 0.0, 0), (0.1, 0.1, 0), (0.2, 0.1, 50), (0.3, 0.2, 200)]


def row(name, det, gt, frames):
    m = track_metrics(gt, track(det, fps=10), frames=frames)
    cells = [f"{m[k]:.1f}" if isinstance(m[k], float) else str(m[k]) for k in KEYS]
    return "| " + name + " | " + " | ".join(cells) + " |"


def main(data: Path) -> None:
    ds = mvbench.load_dataset(data / "wildtrack")
    test = ds.split("test")
    gt = ds.ground_truth("test")
    print("| input | " + " | ".join(KEYS) + " |")
    print("|---" * (len(KEYS) + 1) + "|")
    for name, rel, fmt in [("MVDet `test-demo.txt`", "mvdet_wildtrack/test-demo.txt", "auto"),
                           ("MvCHM `all_res.txt` (`--format mvchm`)", "mvchm_wildtrack/all_res.txt", "mvchm")]:
        det = mvbench.read_detections(data / "predictions" / rel, fmt, grid=ds.grid)
        print(row(name, det[det["frame"].isin(test)], gt, test))
    for variant in ("learned", "bottom"):
        p = REPO / "leaderboard" / "predictions" / f"mvbench-mvchm-baseline-{variant}-wildtrack.txt"
        det = mvbench.read_detections(p, "mvdet", grid=ds.grid)
        print(row(f"mvbench MvCHM baseline ({variant} standing points)", det[det["frame"].isin(test)], gt, test))
    rng = np.random.default_rng(0)
    for sig, miss, nfp in LEVELS:
        d = gt.copy()
        d["x"] += rng.normal(0, sig, len(d))
        d["y"] += rng.normal(0, sig, len(d))
        d = d[rng.random(len(d)) >= miss]
        fp = pd.DataFrame({"frame": rng.choice(np.unique(gt["frame"]), nfp), "x": rng.uniform(-3, 9, nfp),
                           "y": rng.uniform(-9, 27, nfp)})
        d = pd.concat([d[["frame", "x", "y"]], fp])
        print(row(f"GT + noise σ={sig} m, {int(miss * 100)} % missed, {nfp} FP", d, gt, test))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else REPO / "tests" / "data")
