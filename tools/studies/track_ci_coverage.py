"""Coverage of the tracking bootstrap intervals on a simulated process with a known expected value.

    python tools/studies/track_ci_coverage.py [--clips 300] [--truth-clips 600] [--resamples 400] [--frames 40] [--switch-rate 0.03]

A clip is a seeded simulation of the Wildtrack rig (mvbench.synth.people, the shipped density,
20 people, ``--frames`` annotated frames 0.5 s apart) scored against a noisy tracker made from
it: 0.15 m position noise, 8 % missed detections, about one short-lived false track a frame,
and identity switches (each track gets a new id at a rate of ``--switch-rate`` a frame, 3 %). The estimand of each
metric is its expected value over clips of this length, estimated from ``--truth-clips``
independent clips. For ``--clips`` other clips the tool draws ``--resamples`` circular-block
resamples (mvbench's default block, as ``mvbench eval --track``) and counts how often each
95 % interval holds the estimand:

- ``percentile``: the resamples' 2.5 and 97.5 % points (what mvbench reports);
- ``shifted``: the same points minus the resamples' mean lean (mean - point estimate);
- ``basic``: 2 x point - the 97.5 and 2.5 % points.

Also prints the mean share of resamples above the point estimate and the mean lean.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

METRICS = ("MOTA", "IDF1", "HOTA", "DetA", "AssA")


def clip(seed: int, frames: int, switch_rate: float = 0.03):
    """(GT tracks, predicted tracks, frame numbers) of one simulated clip."""
    import pandas as pd
    from mvbench.synth.density import resolve_density
    from mvbench.synth.people import simulate_people
    from mvbench.synth.scene import make_rig

    rig = make_rig("wildtrack")
    dens = resolve_density("wildtrack", rig).within(rig.grid.extent)
    rng = np.random.default_rng(seed)
    t = simulate_people(rig, frames, 20, 0, rng, cameras=rig.cameras(0.1), density=dens)
    fnums = np.arange(frames) * 5
    rows, pred = [], []
    next_id = 1000
    pid = np.arange(t.n_people)
    for f in range(frames):
        switch = rng.random(t.n_people) < switch_rate
        for i in np.flatnonzero(switch):
            pid[i], next_id = next_id, next_id + 1
        for i in range(t.n_people):
            x, y = t.xy[f, i]
            if not rig.grid.contains(np.array([[x, y]]))[0]:
                continue
            rows.append((fnums[f], i, x, y))
            if rng.random() >= 0.08:
                nx, ny = np.array([x, y]) + rng.normal(0, 0.15, 2)
                pred.append((fnums[f], pid[i], nx, ny))
    x0, x1, y0, y1 = rig.grid.extent
    for _ in range(rng.poisson(frames)):           # false tracks: 1-5 frames, standing still
        f0, n = int(rng.integers(0, frames)), int(rng.integers(1, 6))
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        for f in range(f0, min(frames, f0 + n)):
            pred.append((fnums[f], next_id, x, y))
        next_id += 1
    cols = ["frame", "id", "x", "y"]
    return pd.DataFrame(rows, columns=cols), pd.DataFrame(pred, columns=cols), fnums


def point_and_resamples(seed: int, frames: int, n_boot: int, switch_rate: float = 0.03):
    from mvbench.tracking.statistics import (DEFAULT_BLOCK, circular_weights, effective_block, prepare_method,
                                             recomputed_metrics, summed_metrics)
    g, p, fnums = clip(seed, frames, switch_rate)
    prep = prepare_method(g, p, 1.0, fnums)
    ones = np.ones(len(fnums))
    point = {**recomputed_metrics(prep, ones), "MOTA": float(summed_metrics(prep, ones[None, :])["MOTA"][0])}
    if n_boot == 0:
        return point, None
    W = circular_weights(np.random.default_rng(seed + 7), len(fnums), n_boot,
                         effective_block(DEFAULT_BLOCK, len(fnums)))
    res = {k: np.empty(n_boot) for k in METRICS}
    res["MOTA"] = np.asarray(summed_metrics(prep, W)["MOTA"], dtype=np.float64)
    for r, w in enumerate(W):
        m = recomputed_metrics(prep, w)
        for k in METRICS[1:]:
            res[k][r] = m[k]
    return point, res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clips", type=int, default=300)
    ap.add_argument("--truth-clips", type=int, default=600)
    ap.add_argument("--resamples", type=int, default=400)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--switch-rate", type=float, default=0.03, help="per track and frame")
    a = ap.parse_args(argv)
    pts = [point_and_resamples(10_000 + s, a.frames, 0, a.switch_rate)[0] for s in range(a.truth_clips)]
    truth = {k: float(np.mean([q[k] for q in pts])) for k in METRICS}
    spread = {k: float(np.std([q[k] for q in pts])) for k in METRICS}
    hits = {k: {"percentile": 0, "shifted": 0, "basic": 0} for k in METRICS}
    above = {k: [] for k in METRICS}
    lean = {k: [] for k in METRICS}
    for s in range(a.clips):
        point, res = point_and_resamples(s, a.frames, a.resamples, a.switch_rate)
        for k in METRICS:
            v, pt, th = res[k], point[k], truth[k]
            lo, hi = np.percentile(v, [2.5, 97.5])
            b = float(v.mean() - pt)
            hits[k]["percentile"] += lo <= th <= hi
            hits[k]["shifted"] += lo - b <= th <= hi - b
            hits[k]["basic"] += 2 * pt - hi <= th <= 2 * pt - lo
            above[k].append(float(np.mean(v > pt)))
            lean[k].append(b)
    print(f"{a.clips} clips of {a.frames} frames, switch rate {a.switch_rate}, {a.resamples} resamples each; "
          f"estimand = mean over {a.truth_clips} independent clips")
    print(f"{'metric':<6} {'estimand':>9} {'clip sd':>8} {'lean':>6} {'above':>6}   coverage of 95 % intervals: "
          "percentile / shifted / basic")
    for k in METRICS:
        c = {m: hits[k][m] / a.clips for m in hits[k]}
        print(f"{k:<6} {truth[k]:9.2f} {spread[k]:8.2f} {np.mean(lean[k]):+6.2f} {np.mean(above[k]):6.2f}   "
              f"{c['percentile']:.3f} / {c['shifted']:.3f} / {c['basic']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
