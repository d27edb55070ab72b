"""Benchmark of the threshold curve on one crowded scored frame: every GT and prediction in one component.

One frame of N GT points and N scored predictions, uniform in 2 m x 2 m (seeded), scored at
0.5 m: the candidate graph is a single component of N + N nodes, the worst case of the curve's
incremental matching. Prints the wall and CPU time of ``threshold_curve`` and of the unscored
strict ``evaluate`` of the same points (for scale), for N = 1 000 and 2 000 by default.

Usage: python tools/bench/bench_scored_crowded.py [--sizes 1000 2000] [--radius 0.5]
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def crowded_frame(n: int, seed: int = 0):
    """(gt_frame, gt_xy, pred_frame, pred_xy, pred_score): n GT and n predictions in 2 m x 2 m."""
    rng = np.random.default_rng(seed)
    return (np.zeros(n, np.int64), rng.random((n, 2)) * 2.0,
            np.zeros(n, np.int64), rng.random((n, 2)) * 2.0, rng.random(n))


def timed(fn) -> tuple[str, object]:
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return f"{time.perf_counter() - t:.2f} s (cpu {time.process_time() - c:.2f} s)", out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000])
    ap.add_argument("--radius", type=float, default=0.5)
    a = ap.parse_args()
    import pandas as pd

    from mvbench.evaluation.scored.ap import threshold_curve
    from mvbench.evaluation.scoring import evaluate
    for n in a.sizes:
        gf, gxy, pf, pxy, ps = crowded_frame(n)
        t_curve, curve = timed(lambda: threshold_curve(gf, gxy, pf, pxy, ps, radius=a.radius))
        gt = pd.DataFrame({"frame": gf, "x": gxy[:, 0], "y": gxy[:, 1]})
        pred = pd.DataFrame({"frame": pf, "x": pxy[:, 0], "y": pxy[:, 1]})
        t_eval, _ = timed(lambda: evaluate(gt, pred, radius=a.radius))
        print(f"{n} GT + {n} predictions in 2 m x 2 m at {a.radius:g} m: threshold curve {t_curve} "
              f"(final TP {int(curve.TP[-1])}); unscored evaluate {t_eval}")


if __name__ == "__main__":
    main()
