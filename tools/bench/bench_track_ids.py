"""Tracking metrics with many ids: N one-row GT tracks and N one-row predicted tracks.

    python tools/bench/bench_track_ids.py [--ids 15000 200000] [--per-frame 30]

Each GT id appears in one frame only (``--per-frame`` ids per frame, 3 m apart, so no two ids
of a frame compete within the 1 m radius); each prediction lies 0.1 m from one GT row and has
its own id, so every GT id matches exactly one prediction id. The identity assignment then has N ids on each side:
a dense GT ids x prediction ids matrix would need 8 N^2 bytes (1.8 GB at 15 000, 320 GB at
200 000). Prints, per N: wall time of ``track_metrics`` (CLEAR, identity, HOTA, MODA), the peak
memory allocated in a second run under tracemalloc (numpy's buffers included; tracemalloc
slows the run, so the time comes from the first), and IDF1 and MOTA (both 100).
"""
from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
import pandas as pd

from mvbench.tracking.metrics import track_metrics


def make(n: int, per_frame: int):
    """(GT, predictions): ``n`` one-row tracks each, ``per_frame`` of them per frame."""
    k = np.arange(n)
    gt = pd.DataFrame({"frame": k // per_frame, "id": k, "x": (k % per_frame) * 3.0, "y": np.zeros(n)})
    pred = gt.assign(id=k + 10 * n, x=gt["x"] + 0.1)
    return gt, pred


def measure(n: int, per_frame: int) -> dict:
    gt, pred = make(n, per_frame)
    t0 = time.perf_counter()
    m = track_metrics(gt, pred)
    dt = time.perf_counter() - t0
    tracemalloc.start()
    track_metrics(gt, pred)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return {"ids": n, "seconds": dt, "peak_mb": peak / 2 ** 20, "IDF1": m["IDF1"], "MOTA": m["MOTA"]}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ids", type=int, nargs="+", default=[15000, 200000])
    ap.add_argument("--per-frame", type=int, default=30)
    a = ap.parse_args(argv)
    print(f"{'ids':>8} {'seconds':>8} {'peak MB':>8} {'IDF1':>6} {'MOTA':>6}")
    for n in a.ids:
        r = measure(n, a.per_frame)
        print(f"{r['ids']:>8} {r['seconds']:>8.2f} {r['peak_mb']:>8.1f} {r['IDF1']:>6.1f} {r['MOTA']:>6.1f}")


if __name__ == "__main__":
    main()
