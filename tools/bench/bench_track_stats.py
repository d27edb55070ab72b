"""Bootstrap speed: 1 000 resamples of mvbench.tracking.statistics on Wildtrack's test split (the
reference tracker on MVDet's test-demo.txt) and on 5 000 frames x 30 tracks (tools/bench/bench_track.py's
load).

    python tools/bench/bench_track_stats.py [--resamples 1000] [--data DIR] [--hota exact|fixed] [--skip-large]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resamples", type=int, default=1000)
    ap.add_argument("--data", default=os.environ.get("MVBENCH_TEST_DATA", str(Path(__file__).resolve().parents[2] / "tests" / "data")))
    ap.add_argument("--hota", default="exact")
    ap.add_argument("--skip-large", action="store_true")
    a = ap.parse_args(argv)
    from mvbench import read_detections
    from mvbench.datasets import load_dataset
    from mvbench.tracking.gt import split_jumps
    from mvbench.tracking.statistics import prepare_method, resample
    from mvbench.tracking.tracker import track

    ds = load_dataset(Path(a.data) / "wildtrack", kind="wildtrack")
    gt, _ = split_jumps(ds.ground_truth("test"), 10)
    det = read_detections(Path(a.data) / "predictions/mvdet_wildtrack/test-demo.txt", "mvdet", grid=ds.grid)
    loads = [("Wildtrack test, MVDet tracks", gt, track(det, fps=10), ds.split("test"))]
    if not a.skip_large:
        sys.path.insert(0, str(Path(__file__).parent))
        from bench_track import make
        g, p = make(5000, 30)
        loads.append(("5 000 frames x 30 tracks", g, p, None))
    for name, g, p, frames in loads:
        t0 = time.perf_counter()
        prep = prepare_method(g, p, 1.0, frames if frames is not None else np.union1d(g["frame"], p["frame"]))
        t1 = time.perf_counter()
        (s,), mode = resample([prep], a.resamples, 0, 10, a.hota)
        t2 = time.perf_counter()
        print(f"{name}: scoring {t1 - t0:.2f} s, {a.resamples} resamples ({mode} HOTA) {t2 - t1:.2f} s; "
              f"HOTA 95 % CI {np.percentile(s['HOTA'], [2.5, 97.5]).round(2).tolist()}")


if __name__ == "__main__":
    main()
