"""Reference-tracker motion noise on the Wildtrack train split (docs/tracking.md).

    python tools/studies/track_tune.py      (reads tests/data/wildtrack)
"""
import dataclasses

import numpy as np
import pandas as pd

import mvbench
import mvbench.tracking.tracker as T
from mvbench.tracking.metrics import track_metrics
from mvbench.tracking.gt import split_jumps
ds = mvbench.load_dataset(__import__('pathlib').Path(__file__).resolve().parents[2] / 'tests' / 'data' / 'wildtrack')
gt, _ = split_jumps(ds.ground_truth('train'), 10)
levels = [(0.1, 0.1, 0), (0.2, 0.1, 500), (0.3, 0.2, 2000)]
orig = T._params
for sm, sa in [(0.15, 1.5), (0.25, 1.0), (0.25, 0.5), (0.3, 0.5), (0.25, 0.3)]:
    def patched(*a, sm=sm, sa=sa):
        return dataclasses.replace(orig(*a), sigma_meas=sm, sigma_acc=sa)
    T._params = patched
    rng = np.random.default_rng(0); out = []
    for sig, miss, nfp in levels:
        d = gt.copy(); d['x'] += rng.normal(0, sig, len(d)); d['y'] += rng.normal(0, sig, len(d))
        d = d[rng.random(len(d)) >= miss]
        fp = pd.DataFrame({'frame': rng.choice(np.unique(gt['frame']), nfp), 'x': rng.uniform(-3, 9, nfp), 'y': rng.uniform(-9, 27, nfp)})
        m = track_metrics(gt, T.track(pd.concat([d[['frame','x','y']], fp]), fps=10))
        out.append(f"MOTA {m['MOTA']:.1f} IDF1 {m['IDF1']:.1f} HOTA {m['HOTA']:.1f}")
    print(sm, sa, ' | '.join(out))
