#!/usr/bin/env python3
"""The docs/outside.md figure table: the outside annotator on datasets written by `mvbench synth`,
with true and noisy boxes (truth = the sets' own outside files).

    mvbench synth synw --frames 10 --people 20 --outside 30 --scale 1.0 --seed 1
    mvbench synth synm --rig multiviewx --frames 10 --people 20 --outside 30 --scale 1.0 --seed 1
    python tools/studies/outside_figures.py synw synm
"""
from __future__ import annotations

import sys

import numpy as np

from mvbench.datasets import load_dataset
from mvbench.outside.frames import annotate_frames
from mvbench.outside.scoring import score_proposals
from mvbench.views.oracle import detections_from_annotations

NOISE = [({}, {}), ({"jitter": 0.5}, {}), ({"jitter": 1.0}, {}), ({"jitter": 2.0}, {}), ({"miss": 0.1}, {}),
         ({"false": 0.05}, {}), ({"jitter": 1.0, "miss": 0.1, "false": 0.05}, {}),
         ({"jitter": 2.0, "miss": 0.1, "false": 0.05}, {}),
         ({"jitter": 1.0, "miss": 0.1, "false": 0.05}, {"smooth": 2, "track_gate": 1.5}),
         ({"jitter": 2.0, "miss": 0.1, "false": 0.05}, {"smooth": 2, "track_gate": 1.5})]


def main(roots: list[str]) -> None:
    for root in roots:
        ds = load_dataset(root)
        truth = {f: np.array([o.xy for o in ds.outside(f)]).reshape(-1, 2) for f in ds.outside_frames}
        print(f"\n{root}: {ds.kind}, {ds.n_views} views, {len(ds.frames)} frames, "
              f"{sum(len(t) for t in truth.values())} outside people")
        print("| noise | P@0.3 m | R@0.3 m | P@1 m | R@1 m | median error (m) | single-view share | inside-unannotated |")
        print("|---|---|---|---|---|---|---|---|")
        for noise, kw in NOISE:
            res = annotate_frames(ds, detections_from_annotations(ds, outside=True, seed=1, **noise), **kw)
            a, b = score_proposals(res, truth, 0.3), score_proposals(res, truth, 1.0)
            single = sum(len(q.views) == 1 for r in res for q in r.outside) / max(a["proposed"], 1)
            name = ", ".join(f"{k} {v:g}" for k, v in {**noise, **kw}.items()) or "true boxes"
            print(f"| {name} | {a['precision']:.3f} | {a['recall']:.3f} | {b['precision']:.3f} | {b['recall']:.3f} | "
                  f"{a['median_error_m']:.3f} | {single:.2f} | {a['inside_unannotated']} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
