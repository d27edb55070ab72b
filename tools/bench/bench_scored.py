"""Benchmark of the scored-detection core: AP, mAP and the whole threshold curve, in process.

Generates 5 000 frames x 30 people on the Wildtrack area (12 m x 36 m, 150 000 GT points) and
~150 000 scored predictions (GT + 10 cm noise with scores ~ U(0.3, 1), 5 % missed, 5 % false
positives with scores ~ U(0, 0.7); scores rounded to 1e-3, so ties occur), then measures,
best of ``--repeat`` runs:

- AP at 0.5 m + the threshold curve at 0.5 m             (target < 1.5 s)
- mAP (AP at 0.25 / 0.5 / 1 m) + the threshold curve, as separate calls
- ``scored_report``: AP, mAP, curve, oracle, metrics at the threshold from one prepared
  input and one candidate query (what ``mvbench eval`` will call)
- the nuScenes block (the devkit's AP at 0.5 / 1 / 2 / 4 m, from prepared inputs; part of
  ``scored_report``)                                       (target < 0.3 s)
- 1 000 bootstrap resamples of AP                         (reported, no target)

Each line gives the best wall time and the CPU time of that run (on a shared machine the CPU
time is the steadier figure). The worst case of the curve, one crowded frame that is a single
component, has its own benchmark: tools/bench_scored_crowded.py.

Usage: python tools/bench/bench_scored.py [--frames 5000] [--people 30] [--repeat 3] [--bootstrap 1000]
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def make_arrays(n_frames: int, n_people: int, seed: int = 0):
    """GT and scored predictions (metres) as (gt_frame, gt_xy, pred_frame, pred_xy, pred_score)."""
    rng = np.random.default_rng(seed)
    gf = np.repeat(np.arange(n_frames), n_people)
    gxy = rng.random((gf.size, 2)) * [12.0, 36.0] + [-3.0, -9.0]
    keep = rng.random(gf.size) > 0.05
    n_fp = int(0.05 * gf.size)
    pf = np.concatenate([gf[keep], rng.integers(0, n_frames, n_fp)])
    pxy = np.vstack([gxy[keep] + rng.normal(0, 0.1, (int(keep.sum()), 2)),
                     rng.random((n_fp, 2)) * [12.0, 36.0] + [-3.0, -9.0]])
    ps = np.round(np.concatenate([rng.uniform(0.3, 1.0, int(keep.sum())), rng.uniform(0.0, 0.7, n_fp)]), 3)
    order = np.argsort(pf, kind="stable")
    return gf, gxy, pf[order], pxy[order], ps[order]


def best_of(fn, repeat: int) -> tuple[str, object]:
    """'<best wall> s (cpu <its cpu> s)' over ``repeat`` runs, and the last result."""
    runs, out = [], None
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        runs.append((time.perf_counter() - t, time.process_time() - c))
    wall, cpu = min(runs)
    return f"{wall:.3f} s (cpu {cpu:.3f} s)", out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5000)
    ap.add_argument("--people", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--bootstrap", type=int, default=1000)
    a = ap.parse_args()
    t0 = time.perf_counter()
    from mvbench.evaluation.scored.ap import (ap_bootstrap_ci, average_precision, mean_ap,
                                           oracle_threshold, threshold_curve)
    from mvbench.evaluation.scored.nuscenes_ap import nuscenes_of
    from mvbench.evaluation.scored.ap import prepare
    from mvbench.evaluation.scored.threshold_protocol import scored_report
    t_import = time.perf_counter() - t0
    arrays = make_arrays(a.frames, a.people)
    print(f"{a.frames} frames, {arrays[0].size} GT, {arrays[2].size} predictions, "
          f"{np.unique(arrays[4]).size} distinct scores; import {t_import:.3f} s")

    t_ap, res = best_of(lambda: average_precision(*arrays, radius=0.5), a.repeat)
    t_curve, curve = best_of(lambda: threshold_curve(*arrays, radius=0.5), a.repeat)
    t_map, m = best_of(lambda: mean_ap(*arrays), a.repeat)
    t_both, _ = best_of(lambda: (average_precision(*arrays, radius=0.5), threshold_curve(*arrays, radius=0.5)), a.repeat)
    t_all, _ = best_of(lambda: (mean_ap(*arrays), threshold_curve(*arrays, radius=0.5)), a.repeat)
    t_report, _ = best_of(lambda: scored_report(*arrays, radius=0.5), a.repeat)
    inp = prepare(*arrays)
    t_nusc, nusc = best_of(lambda: nuscenes_of(inp), a.repeat)
    orc = oracle_threshold(curve)
    print(f"AP@0.5 {res.AP:.2f}  mAP {m['mAP']:.2f}  oracle MODA {orc['MODA']:.2f} at {orc['threshold']:g}")
    print(f"AP@0.5            {t_ap}")
    print(f"threshold curve   {t_curve}  ({curve.threshold.size} thresholds)")
    print(f"mAP (3 radii)     {t_map}")
    print(f"AP + curve        {t_both}  (target < 1.5 s)")
    print(f"mAP + curve       {t_all}")
    print(f"scored_report     {t_report}  (AP, mAP, curve, oracle, nuScenes block)")
    print(f"nuScenes block    {t_nusc}  (target < 0.3 s; mAP {nusc['mAP']:.2f}, AP@0.5 {nusc['AP@0.5']:.2f})")
    if a.bootstrap:
        t_boot, ci = best_of(lambda: ap_bootstrap_ci(res, n_boot=a.bootstrap, seed=0), 1)
        print(f"AP bootstrap x{a.bootstrap}  {t_boot}  CI {ci}")


if __name__ == "__main__":
    main()
