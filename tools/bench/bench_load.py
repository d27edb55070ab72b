#!/usr/bin/env python3
"""Benchmark the foundation: `import mvbench`, and loading all 400 Wildtrack annotation files +
building the ground-truth table, parsing every file (mvbench's cache of parsed annotations
off) and with the parsed arrays read from the cache (a cache of the benchmark's own). Targets:
import < 0.5 s without torch/cv2/matplotlib; load + ground truth < 1 s. Prints the best of N
runs, each in a fresh interpreter.

    python tools/bench/bench_load.py [--data tests/data] [--repeat 5]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

IMPORT = ("import time; t = time.perf_counter(); import mvbench, sys; "
          "dt = time.perf_counter() - t; import json; "
          "print(json.dumps({'s': dt, 'heavy': [m for m in ('torch', 'cv2', 'matplotlib') if m in sys.modules]}))")
LOAD = ("import time, json; t = time.perf_counter(); import mvbench; "
        "ds = mvbench.load_dataset({root!r}); t1 = time.perf_counter(); gt = ds.ground_truth('all'); "
        "t2 = time.perf_counter(); print(json.dumps({{'load': t1 - t, 'gt': t2 - t1, 'total': t2 - t, 'rows': len(gt)}}))")


def run(code: str, cache: str = "off") -> dict:
    env = {**os.environ, "MVBENCH_CACHE": cache}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    return json.loads(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "tests" / "data"))
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    imports = [run(IMPORT) for _ in range(a.repeat)]
    best = min(imports, key=lambda r: r["s"])
    print(f"import mvbench: best {best['s'] * 1000:.0f} ms of {a.repeat}; heavy modules loaded: {best['heavy'] or 'none'}")
    root = str(Path(a.data) / "wildtrack")
    with tempfile.TemporaryDirectory() as cache:
        run(LOAD.format(root=root), cache)                 # fills the benchmark's cache
        size = sum(f.stat().st_size for f in Path(cache).rglob("*.arrays"))
        print(f"the cache's entry for Wildtrack's annotations: {size / 2 ** 20:.1f} MiB")
        for what, where in (("parsed", "off"), ("from the cache", cache)):
            loads = [run(LOAD.format(root=root), where) for _ in range(a.repeat)]
            b = min(loads, key=lambda r: r["total"])
            print(f"Wildtrack, 400 annotation files -> ground truth ({b['rows']} rows), {what}, including import: "
                  f"best {b['total'] * 1000:.0f} ms (load {b['load'] * 1000:.0f} ms, table {b['gt'] * 1000:.0f} ms) "
                  f"of {a.repeat}")


if __name__ == "__main__":
    main()
