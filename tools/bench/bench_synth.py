#!/usr/bin/env python3
"""Benchmark `mvbench synth`: wall time, CPU time and peak memory of a fresh process.

Default: the target case, 40 frames x 7 views (Wildtrack-like rig) at --scale 0.25, which must
take under 30 s and 2 GiB. The generator runs in a child process so that its peak resident set
size is measured alone (resource.getrusage(RUSAGE_CHILDREN)). Exit status 1 when a target is
missed.

    python tools/bench/bench_synth.py [--frames 40] [--rig wildtrack] [--scale 0.25] [--image-format png]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

CHILD = """
import json, sys, time
from mvbench.synth.scene import synth
a = json.loads(sys.argv[1])
t = time.perf_counter()
r = synth(a.pop("out"), **a)
print(json.dumps({"seconds": r.seconds, "images": r.n_images, "boxes": r.n_boxes, "views": r.rig.n_views}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rig", default="wildtrack")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--people", type=int, default=20)
    ap.add_argument("--outside", type=int, default=10)
    ap.add_argument("--scale", type=float, default=0.25)
    ap.add_argument("--image-format", default=None, help="png or jpg (default: the rig's, png for wildtrack)")
    ap.add_argument("--max-seconds", type=float, default=30.0)
    ap.add_argument("--max-gib", type=float, default=2.0)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_synth_") as tmp:
        job = {"out": os.path.join(tmp, "set"), "rig": args.rig, "frames": args.frames, "people": args.people,
               "outside": args.outside, "scale": args.scale, "image_format": args.image_format}
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(job)], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode:
            sys.stderr.write(proc.stderr)
            return 2
        ru = resource.getrusage(resource.RUSAGE_CHILDREN)
        size = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(job["out"]) for f in fs)
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    peak_gib = ru.ru_maxrss * 1024 / 2 ** 30  # ru_maxrss is KiB on Linux
    cpu = ru.ru_utime + ru.ru_stime
    n_views = info.get("views") or info["images"] // args.frames
    print(f"mvbench synth --rig {args.rig} --frames {args.frames} --scale {args.scale}: "
          f"{args.frames} frames x {n_views} views = {info['images']} images, {info['boxes']} boxes, "
          f"{size / 2 ** 20:.1f} MiB on disk")
    print(f"  wall time  {wall:6.1f} s   (target < {args.max_seconds:g} s; includes Python start-up and imports)")
    print(f"  CPU time   {cpu:6.1f} s   (user + system; {os.cpu_count()} CPUs here)")
    print(f"  peak RSS   {peak_gib:6.3f} GiB (target < {args.max_gib:g} GiB)")
    s = info["seconds"]
    print("  stages     " + ", ".join(f"{k} {v:.1f} s" for k, v in s.items() if k != "total"))
    ok = wall < args.max_seconds and peak_gib < args.max_gib
    print("  result     " + ("PASS" if ok else "FAIL"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
