"""Benchmark of `mvbench eval` on a large synthetic field-format pair, against its speed targets.

Generates 5 000 frames x 30 people on the Wildtrack grid (150 000 GT points) and ~150 000
predictions (GT + 10 cm noise, 5 % missed, 5 % false positives) as `frame gx gy` text, then
measures, best of ``--repeat`` runs:

- in-process read of both files + scoring, in each mode (strict, pyeval, matlab; target < 0.3 s)
- the whole `mvbench eval` command, interpreter included, in each mode (target < 1.5 s strict,
  < 1.0 s pyeval / matlab), printed side by side with the in-process figures
- 1 000 frame-bootstrap resamples on top                 (target < 1 s more)
- `mvbench eval --help`                                  (target < 0.5 s)
- the whole command on the same predictions with a score column (``frame gx gy score``,
  ``--score-column 4``): AP, mAP, the nuScenes block and the whole threshold curve (target < 1.0 s)

With ``--whole`` only the whole command runs (once per ``--repeat``, bootstrap 1000 as a user
would) and its wall time and peak memory (the child's maximum resident set) are printed: the
scale check is ``--frames 333334 --whole`` (10 M predictions; target < 20 s, < 1.5 GB).

The commands run as tools/bench/benchlib.py says: this checkout's code, bytecode cached after one
untimed run (``--compile``: as the environment has it, e.g. recompiled on each run where
PYTHONDONTWRITEBYTECODE is set); the last line gives the machine's load.

Usage: python tools/bench/bench_eval.py [--frames 5000] [--people 30] [--repeat 5] [--keep DIR] [--whole]
       [--compile]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchlib import compile_each_run, conditions, run_timed, time_cmd

MODES = ("strict", "pyeval", "matlab")


def make_files(d: Path, n_frames: int, n_people: int, seed: int = 0) -> tuple[Path, Path]:
    rng = np.random.default_rng(seed)
    frames = np.repeat(np.arange(n_frames), n_people)
    cells = rng.integers(0, [480, 1440], size=(frames.size, 2))
    gt = d / "gt.txt"
    _write_ints(gt, np.column_stack([frames, cells]))
    keep = rng.random(frames.size) > 0.05
    pc = np.rint(cells[keep] + rng.normal(0, 4, (keep.sum(), 2))).clip([0, 0], [479, 1439])
    n_fp = int(0.05 * frames.size)
    fpf = rng.integers(0, n_frames, n_fp)
    fpc = rng.integers(0, [480, 1440], size=(n_fp, 2))
    pf = np.concatenate([frames[keep], fpf])
    pcs = np.vstack([pc, fpc])
    order = np.argsort(pf, kind="stable")
    pred = d / "pred.txt"
    _write_ints(pred, np.column_stack([pf[order], pcs[order]]).astype(np.int64))
    return gt, pred


def make_scored(d: Path, pred: Path, seed: int = 0) -> Path:
    """``pred`` with a 4th column: a score in 0.000..1.000 (1 001 distinct values), seeded."""
    rng = np.random.default_rng(seed)
    a = np.loadtxt(pred, dtype=np.int64).reshape(-1, 3)
    s = np.round(rng.random(a.shape[0]), 3)
    out = d / "scored.txt"
    with open(out, "w") as f:
        f.write("".join(f"{r[0]} {r[1]} {r[2]} {v:.3f}\n" for r, v in zip(a.tolist(), s.tolist())))
    return out


def _write_ints(path: Path, a: np.ndarray) -> None:
    """``%d`` rows like np.savetxt, but fast enough for 10 M rows (pandas' C writer when large)."""
    if a.shape[0] < 1_000_000:
        np.savetxt(path, a, fmt="%d")
        return
    import pandas as pd
    pd.DataFrame(a.astype(np.int64)).to_csv(path, sep=" ", header=False, index=False, lineterminator="\n")


def whole_command(args, repeat):
    """Wall time of each run and the peak RSS (MiB) of the largest child so far."""
    import resource

    ts, _, out = run_timed(args, repeat)
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0     # kB on Linux
    return ts, rss, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=5000)
    ap.add_argument("--people", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--keep", type=lambda v: Path(v).resolve(), default=None,
                    help="write the files here and keep them (reused if there)")
    ap.add_argument("--whole", action="store_true", help="only the whole command: wall time and peak memory")
    ap.add_argument("--compile", action="store_true", help="time the commands without a bytecode cache (benchlib)")
    a = ap.parse_args(argv)
    compile_each_run(a.compile)
    tmp = None
    if a.keep:
        a.keep.mkdir(parents=True, exist_ok=True)
        d = a.keep
    else:
        tmp = tempfile.TemporaryDirectory()
        d = Path(tmp.name)
    gt, pred = d / "gt.txt", d / "pred.txt"
    if not (a.keep and gt.exists() and pred.exists()):
        gt, pred = make_files(d, a.frames, a.people)
    n_gt = sum(1 for _ in open(gt))
    n_pr = sum(1 for _ in open(pred))
    print(f"files: {n_gt} GT points, {n_pr} predictions, {a.frames} frames (field format, {d})")
    if a.whole:
        args = [sys.executable, "-m", "mvbench", "eval", str(pred), "--gt", str(gt)]
        ts, rss, out = whole_command(args, a.repeat)
        print(out.splitlines()[-2] if out.count("\n") > 2 else out)
        print(f"whole command (1000 resamples): wall {', '.join(f'{t:.1f}' for t in ts)} s (best {min(ts):.1f} s), "
              f"peak RSS {rss:.0f} MiB   [target < 20 s, < 1.5 GB for 10 M rows]")
        print(conditions())
        if tmp is not None:
            tmp.cleanup()
        return

    import mvbench
    from mvbench.evaluation.statistics import paired_bootstrap
    from mvbench.evaluation.files.readers import read_detections
    from mvbench.grid import WILDTRACK_GRID

    frames = list(range(a.frames))
    mvbench.evaluate(read_detections(gt, grid=WILDTRACK_GRID).head(100),
                     read_detections(pred, grid=WILDTRACK_GRID).head(100))     # warm imports
    res = {}
    for mode in MODES:
        ts, cs = [], []
        for _ in range(a.repeat):
            t, c = time.perf_counter(), time.process_time()
            g = read_detections(gt, grid=WILDTRACK_GRID)
            p = read_detections(pred, grid=WILDTRACK_GRID)
            r = mvbench.evaluate(g, p, compat=mode, frames=frames if mode == "strict" else None, grid=WILDTRACK_GRID)
            ts.append(time.perf_counter() - t)
            cs.append(time.process_time() - c)
        res[mode] = ((min(ts), statistics.median(ts)), min(cs), r)
    exe = [sys.executable, "-m", "mvbench"]
    base = exe + ["eval", str(pred), "--gt", str(gt), "--quiet"]
    whole = {mode: time_cmd(base + ["--bootstrap", "0", "--compat", mode], a.repeat) for mode in MODES}
    print(f"{'mode':<7} {'in process: best / median / cpu (s)':<38} {'whole command, no bootstrap':<30} result")
    for mode in MODES:
        (b, m), c, r = res[mode]
        wb, wm, wc = whole[mode]
        print(f"{mode:<7} {b:6.3f} / {m:6.3f} / {c:6.3f}{'':<17} {wb:6.3f} / {wm:6.3f} / {wc:6.3f}   {r.summary()}")
    print("targets: in process < 0.3 s (each mode), whole command < 1.5 s (strict) / < 1.0 s (pyeval, matlab)")
    ts, cs = [], []
    counts = res["strict"][2].counts_matrix()
    for _ in range(a.repeat):
        t, c = time.perf_counter(), time.process_time()
        paired_bootstrap([counts], 1000, 0)
        ts.append(time.perf_counter() - t)
        cs.append(time.process_time() - c)
    b, m = min(ts), statistics.median(ts)
    print(f"in-process 1000 bootstrap resamples: best {b:.3f} s, median {m:.3f} s, cpu {min(cs):.3f} s")
    b0, m0, c0 = whole["strict"]
    b1, m1, c1 = time_cmd(base + ["--bootstrap", "1000"], a.repeat)
    print(f"whole command (strict), 1000 resamples: best {b1:.3f} s, median {m1:.3f} s, cpu {c1:.3f} s; bootstrap adds "
          f"{b1 - b0:.3f} s wall, {c1 - c0:.3f} s cpu   [target < 1 s more]")
    scored = d / "scored.txt"
    if not (a.keep and scored.exists()):
        scored = make_scored(d, pred)
    sc = exe + ["eval", str(scored), "--gt", str(gt), "--score-column", "4", "--quiet", "--bootstrap", "0"]
    bs, ms, cs_ = time_cmd(sc, a.repeat)
    print(f"whole command, scored ({n_pr} predictions, AP + mAP + whole curve, protocol unknown): best {bs:.3f} s, "
          f"median {ms:.3f} s, cpu {cs_:.3f} s   [target < 1.0 s]")
    bt, mt, ct = time_cmd(sc + ["--threshold", "0.5"], a.repeat)
    print(f"whole command, scored, --threshold 0.5: best {bt:.3f} s, median {mt:.3f} s, cpu {ct:.3f} s   [target < 1.0 s]")
    bh, mh, ch = time_cmd(exe + ["eval", "--help"], a.repeat)
    print(f"mvbench eval --help: best {bh:.3f} s, median {mh:.3f} s, cpu {ch:.3f} s   [target < 0.5 s]")
    print(conditions() + ": wall times inflate with load, cpu times much less")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
