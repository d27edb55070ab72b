"""Tracking speed: 5 000 frames x 30 tracks (seeded random walks, noisy predictions with misses,
false positives and identity changes).

    python tools/bench/bench_track.py [--frames 5000] [--tracks 30] [--repeat 3] [--no-oracle] [--compile]

Prints: the whole ``mvbench eval PRED --track --gt GT --bootstrap 0`` command on CSV track files,
interpreter start and file reading included (best and median of --repeat, and the best CPU
time; target < 1.0 s; the commands run as tools/bench/benchlib.py says: this checkout, bytecode
cached unless --compile), where its time goes (interpreter and the command's imports, reading
both files in process), mvbench's tracking metrics in process (best of --repeat), the same data
through py-motmetrics (CLEAR MOT + identity, as EarlyBird feeds it: one update per frame) when it
is installed, the ratio (target >= 20x) and whether the numbers agree; and the reference
tracker's frames/s.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from benchlib import compile_each_run, conditions, time_cmd

from mvbench.evaluation.matching.strict import RADIUS_TOL
from mvbench.tracking.metrics import track_metrics
from mvbench.tracking.tracker import track


def make(frames: int, tracks: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    fr = np.repeat(np.arange(frames) * 5, tracks)
    ids = np.tile(np.arange(tracks), frames)
    walk = np.cumsum(rng.normal(0, 0.2, (frames, tracks, 2)), 0) + rng.uniform(0, 30, (1, tracks, 2))
    gt = pd.DataFrame({"frame": fr, "id": ids, "x": walk[..., 0].ravel(), "y": walk[..., 1].ravel()})
    pr = gt.assign(x=gt["x"] + rng.normal(0, 0.2, len(gt)), y=gt["y"] + rng.normal(0, 0.2, len(gt)))
    pr = pr[rng.random(len(pr)) > 0.05]
    pr = pr.assign(id=pr["id"] + 1000 * ((pr["frame"] // 5 + pr["id"] * 97) // 700))   # identity changes
    n_fp = len(gt) // 20
    fp = pd.DataFrame({"frame": rng.choice(np.arange(frames) * 5, n_fp), "id": 10 ** 6 + np.arange(n_fp),
                       "x": rng.uniform(0, 30, n_fp), "y": rng.uniform(0, 30, n_fp)})
    return gt, pd.concat([pr, fp], ignore_index=True)


def best(fn, repeat):
    out, t = None, float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return out, t


def whole_command(gt, pred, repeat):
    """Best and median wall time and best CPU time (user + sys) of the whole ``mvbench eval
    --track`` on CSV files of ``gt`` and ``pred`` (CPU time is the figure to read on a loaded machine)."""
    from mvbench.tracking.files import write_tracks

    with tempfile.TemporaryDirectory() as d:
        write_tracks(gt, Path(d) / "gt.csv")
        write_tracks(pred, Path(d) / "pred.csv")
        args = [sys.executable, "-m", "mvbench", "eval", str(Path(d) / "pred.csv"), "--track",
                "--gt", str(Path(d) / "gt.csv"), "--bootstrap", "0"]
        return time_cmd(args, repeat)          # best wall, median wall, best CPU


def motmetrics_run(gt, pred, radius=1.0):
    import motmetrics as mm
    acc = mm.MOTAccumulator()
    g = {f: d for f, d in gt.sort_values(["frame", "id"]).groupby("frame")}
    p = {f: d for f, d in pred.sort_values(["frame", "id"]).groupby("frame")}
    for f in np.union1d(gt["frame"], pred["frame"]):
        a, b = g.get(f, gt.iloc[:0]), p.get(f, pred.iloc[:0])
        dx = a["x"].to_numpy()[:, None] - b["x"].to_numpy()[None, :]
        dy = a["y"].to_numpy()[:, None] - b["y"].to_numpy()[None, :]
        d = np.sqrt(dx * dx + dy * dy)
        d[d > radius + RADIUS_TOL] = np.nan
        acc.update(a["id"].tolist(), b["id"].tolist(), d, frameid=int(f))
    s = mm.metrics.create().compute(acc, metrics=["mota", "motp", "idf1", "num_switches", "num_fragmentations",
                                                  "mostly_tracked"], name="x").iloc[0]
    return {"MOTA": 100 * s["mota"], "MOTP_m": s["motp"], "IDF1": 100 * s["idf1"], "IDSW": int(s["num_switches"]),
            "Frag": int(s["num_fragmentations"]), "MT": int(s["mostly_tracked"])}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=5000)
    ap.add_argument("--tracks", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-oracle", action="store_true")
    ap.add_argument("--compile", action="store_true", help="time the commands without a bytecode cache (benchlib)")
    a = ap.parse_args()
    compile_each_run(a.compile)
    gt, pred = make(a.frames, a.tracks)
    print(f"data: {a.frames} frames x {a.tracks} tracks: {len(gt)} GT rows, {len(pred)} predictions")
    t_best, t_med, cpu = whole_command(gt, pred, a.repeat)
    print(f"whole `mvbench eval PRED --track --gt GT --bootstrap 0` (CSV files, interpreter included): "
          f"{t_best:.3f} s wall best, {t_med:.3f} s median of {a.repeat}, {cpu:.3f} s CPU best (target < 1.0 s)")
    imp = time_cmd([sys.executable, "-c", "import mvbench.cli, mvbench.commands.eval, mvbench.tracking.eval_files"],
                   a.repeat)
    with tempfile.TemporaryDirectory() as d:
        from mvbench.tracking.files import read_track_table, write_tracks
        write_tracks(gt, Path(d) / "gt.csv")
        write_tracks(pred, Path(d) / "pred.csv")
        _, t_read = best(lambda: [read_track_table(Path(d) / n) for n in ("gt.csv", "pred.csv")], a.repeat)
    print(f"  of which: interpreter + the command's imports (numpy, click, mvbench) {imp[0]:.3f} s wall best; "
          f"reading both CSV files in process {t_read:.3f} s; the rest is scoring and the report")
    ours, t_ours = best(lambda: track_metrics(gt, pred, 1.0), a.repeat)
    print(f"mvbench tracking metrics (CLEAR, identity, HOTA, MODA) in process: {t_ours:.3f} s")
    print("  " + ", ".join(f"{k} {ours[k]:.4f}" if isinstance(ours[k], float) else f"{k} {ours[k]}"
                          for k in ("MOTA", "MOTP_m", "IDF1", "IDSW", "Frag", "MT", "HOTA")))
    if not a.no_oracle:
        try:
            ref, t_ref = best(lambda: motmetrics_run(gt, pred), 1)
        except ImportError:
            print("py-motmetrics not installed: no comparison")
        else:
            same = all(abs(ours[k] - v) <= 1e-9 for k, v in ref.items())
            print(f"py-motmetrics (CLEAR + identity only): {t_ref:.3f} s; mvbench is {t_ref / t_ours:.1f}x faster; "
                  f"same numbers: {'yes' if same else 'NO ' + str(ref)}")
    det = pred[["frame", "x", "y"]]
    tr, t_tr = best(lambda: track(det, fps=10), a.repeat)
    print(f"reference tracker: {a.frames / t_tr:.0f} frames/s ({t_tr:.3f} s, {tr['id'].nunique()} tracks)")
    print(conditions())


if __name__ == "__main__":
    main()
