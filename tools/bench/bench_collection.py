"""Benchmark of a GMVD-sized collection: loading its annotations and scoring a prediction file
with a ``sequence`` column (`mvbench eval PRED --root COLLECTION`), against the speed targets.

Builds (not timed) a collection like GMVD's: 53 sequences under DATASETS/scene<k>/config<c>/seq<s>/
(7 scenes), each a MultiviewX-layout folder (the test data's MultiviewX calibration, a config.json
with its own grid) with ``--frames`` annotation files of ``--people`` people (53 x 113 = 5 989
frame files, as GMVD's 4 983 + 1 012), and the two split files (scene 5 held out for test). The
prediction file is the ground truth of every frame (``--split all``: ~150 000 points) with 10 cm
noise, 5 % missed and 5 % false positives, as CSV ``sequence,frame,x,y``. Measures, best of
``--repeat``:

- in process: parsing every sequence's annotations into the ground-truth table
  (``load_collection(root).ground_truth('all')``, no cache), and ``mvbench info ROOT`` as a command;
- the whole ``mvbench eval PRED --root ROOT --split all`` command (best, median, CPU time): its
  first run (an empty cache: every file parsed, mvbench's cache of parsed annotations filled),
  later runs (the parsed arrays read back) — the target, < 2 s whole command, holds for both —,
  with the two-level bootstrap (1 000 resamples), and with the cache off; then the first run
  and the cache-off run in alternating pairs (what writing the cache costs, drift aside);
- where the time goes: ``json.loads`` of every file against mvbench's typed decode (the fast
  path of datasets/annotation_decoder.py), the ground truth parsed and from the cache, the
  prediction file, the whole evaluation.

The runs use caches of their own under the work folder, never the user's.

Usage: python tools/bench/bench_collection.py [--sequences 53] [--frames 113] [--people 25] [--repeat 3]
       [--keep DIR]
"""
from __future__ import annotations

import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from benchlib import arguments, best, best_command, conditions, run_timed, work_dir

REPO = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get("MVBENCH_TEST_DATA", REPO / "tests" / "data"))
CACHE = "MVBENCH_CACHE"       # mvbench's cache of parsed annotation files (mvbench.datasets.cache)
GRID = (640, 1000)            # MultiviewX's [R, C] as GMVD's config.json writes it (cells of 2.5 cm)


def names(n_seq: int) -> list[tuple[int, str]]:
    """(scene, sequence name) of ``n_seq`` sequences spread over 7 scenes, 2 configs each."""
    out = []
    for i in range(n_seq):
        scene = i % 7 + 1
        config = (i // 7) % 2 + 1
        seq = i // 14 + 1
        out.append((scene, f"DATASETS/scene{scene}/config{config}/seq{seq}"))
    return out


def build(root: Path, n_seq: int, n_frames: int, n_people: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    src = DATA / "multiviewx" / "calibrations"
    if not src.is_dir():
        raise SystemExit(f"no MultiviewX calibrations at {src} (set MVBENCH_TEST_DATA)")
    cfg = {"Dataset": "MultiviewX", "num_cam": 6, "num_frames": n_frames, "img_shape": [1080, 1920],
           "grid_shape": list(GRID), "grid_cell": 0.025, "origin": [0, 0], "region_size": [16, 25]}
    train, test = [], []
    for scene, name in names(n_seq):
        d = root / name
        shutil.copytree(src, d / "calibrations")
        (d / "config.json").write_text(json.dumps(cfg))
        ann = d / "annotations_positions"
        ann.mkdir()
        for f in range(n_frames):
            pos = rng.choice(GRID[0] * GRID[1], n_people, replace=False)
            seen = rng.random((n_people, 6)) < 0.5          # each person in about half of the views
            seen[:, 0] = True
            box = rng.integers(0, 1000, (n_people, 6, 2)).tolist()
            recs = [{"personID": int(i), "positionID": int(p),
                     "views": [{"viewNum": v, "xmin": box[i][v][0], "ymin": box[i][v][1], "xmax": box[i][v][0] + 60,
                                "ymax": box[i][v][1] + 170} if seen[i, v] else
                               {"viewNum": v, "xmin": -1, "ymin": -1, "xmax": -1, "ymax": -1} for v in range(6)]}
                    for i, p in enumerate(pos)]
            (ann / f"{f:05d}.json").write_text(json.dumps(recs))
        (test if scene == 5 else train).append(name)
    (root / "train_datapath.csv").write_text("".join(f"train,./GMVD_DATA/{n},1,0\n" for n in train))
    (root / "test_datapath.csv").write_text("".join(f"test,./GMVD_DATA/{n},0,0\n" for n in test))


def predictions(root: Path, out: Path, seed: int = 0) -> int:
    from mvbench.datasets.collection import load_collection

    import pandas as pd
    rng = np.random.default_rng(seed)
    gt = load_collection(root).ground_truth("all")
    keep = rng.random(len(gt)) > 0.05
    p = gt[keep].copy()
    p["x"] += rng.normal(0, 0.1, len(p))
    p["y"] += rng.normal(0, 0.1, len(p))
    fp = gt.sample(n=int(0.05 * len(gt)), random_state=seed).copy()
    fp["x"] = rng.uniform(0, 25, len(fp))
    fp["y"] = rng.uniform(0, 16, len(fp))
    p = pd.concat([p, fp]).sort_values(["sequence", "frame"], kind="stable")
    p[["sequence", "frame", "x", "y"]].to_csv(out, index=False, float_format="%.4f")
    return len(p)


def phases(root: Path, pred: Path, repeat: int) -> None:
    """Where the eval command's time goes, in process: JSON parsing alone, the ground truth read
    (one forked process per core, as eval reads it) parsed and from the cache, the prediction
    file read and split, and the whole evaluation (from the cache)."""
    cached = os.environ[CACHE]
    from mvbench.datasets.collection import load_collection, read_truths
    from mvbench.evaluation.collection import load_collection_gt, sequence_tables
    from mvbench.evaluation.run import evaluate_files

    files = sorted(root.glob("DATASETS/*/*/*/annotations_positions/*.json"))
    texts = [f.read_bytes() for f in files]
    t_json = best(lambda: [json.loads(b) for b in texts], repeat)
    print(f"  json.loads of the {len(files)} annotation files' bytes: {t_json:.3f} s (one process)")
    from mvbench.datasets.annotation_decoder import decode_frames
    t_fast = best(lambda: decode_frames(texts, 6, GRID[0] * GRID[1]), repeat)
    print(f"  mvbench's typed decode of the same bytes to arrays (the fast path): {t_fast:.3f} s (one process)")
    c = load_collection(root)
    frames = c.split_frames("all")
    os.environ[CACHE] = "off"
    print(f"  ground truth of every sequence (read_truths), parsed: {best(lambda: read_truths(c, frames), repeat):.3f} s")
    os.environ[CACHE] = cached
    print(f"  ground truth of every sequence (read_truths), from the cache: "
          f"{best(lambda: read_truths(c, frames), repeat):.3f} s")
    cg = load_collection_gt(root, "all")
    t_csv = best(lambda: sequence_tables(pred, "auto", {}, cg, False), repeat)
    print(f"  prediction CSV read and split by sequence: {t_csv:.3f} s")
    t_all = best(lambda: evaluate_files([str(pred)], root=str(root), split="all", bootstrap=0), repeat)
    print(f"  the whole evaluation (evaluate_files): {t_all:.3f} s")


def run(args, repeat: int, env, label: str, target: bool = False) -> str:
    """Time the whole command ``mvbench ARGS``; print best, median and best CPU; its stdout."""
    walls, cpus, out = run_timed([sys.executable, "-m", "mvbench", *map(str, args)], repeat, env=env)
    print(f"whole command, {label}: best {min(walls):.3f} s, median {statistics.median(walls):.3f} s "
          f"(CPU {min(cpus):.3f} s)" + ("   [target < 2 s]" if target else ""))
    return out


def pairs(args, repeat: int, empty_cache) -> None:
    """The first run and the cache-off run in alternating pairs (the machine drifts between the
    blocks above, so only pairs compare them): their medians and the median of the pairs' ratios."""
    first, off = [], []
    for _ in range(repeat):
        first += run_timed([sys.executable, "-m", "mvbench", *map(str, args)], 1, env=empty_cache)[0]
        off += run_timed([sys.executable, "-m", "mvbench", *map(str, args)], 1, env={CACHE: "off"})[0]
    ratio = statistics.median(a / b for a, b in zip(first, off))
    print(f"alternating pairs: first run median {statistics.median(first):.3f} s, cache off median "
          f"{statistics.median(off):.3f} s; median ratio first / off {ratio:.2f} (writing the cache costs this)")


def main(argv=None) -> None:
    a = arguments(__doc__, argv, sequences=53, frames=113, people=25)
    top, tmp = work_dir(a.keep)
    root, pred = top / "collection", top / "pred.csv"
    os.environ[CACHE] = str(top / "caches" / "warm")       # the benchmark's own cache, never the user's
    if not root.is_dir():
        t = time.perf_counter()
        build(root, a.sequences, a.frames, a.people)
        n = predictions(root, pred)
        print(f"built {a.sequences} sequences x {a.frames} frames, {n} predictions in {time.perf_counter() - t:.1f} s")
    n_files = sum(1 for _ in root.glob("DATASETS/*/*/*/annotations_positions/*.json"))
    n_pred = sum(1 for _ in open(pred)) - 1
    print(f"collection: {a.sequences} sequences, {n_files} annotation files; {n_pred} predictions ({top})")

    from mvbench.datasets.collection import load_collection
    caches = top / "caches"
    caches.mkdir(parents=True, exist_ok=True)

    def empty_cache() -> dict:                     # a run that finds nothing parsed before it
        return {CACHE: tempfile.mkdtemp(prefix="empty-", dir=caches)}
    warm = {CACHE: os.environ[CACHE]}
    os.environ[CACHE] = "off"
    load = best(lambda: load_collection(root).ground_truth("all"), a.repeat)
    gt = load_collection(root).ground_truth("all")
    print(f"in process, every annotation parsed into the GT table, one process, no cache ({len(gt)} points): "
          f"best {load:.3f} s")
    info, _ = best_command(["info", root], a.repeat, warm)
    print(f"whole command, mvbench info ROOT: best {info:.3f} s")
    args = ["eval", pred, "--root", root, "--split", "all", "--bootstrap", "0"]
    run(args, a.repeat, empty_cache, "mvbench eval PRED --root ROOT --split all, no bootstrap, first run (empty "
        "cache: every file parsed, the cache filled)", target=True)
    best_command(args, 1, warm)
    out = run(args, a.repeat, warm, "the same again (the files' parsed arrays from the cache)", target=True)
    line = next(ln for ln in out.splitlines() if "(pooled)" in ln)
    print(f"  {' '.join(line.split())}")
    run(["eval", pred, "--root", root, "--split", "all"], a.repeat, warm,
        "the same with the two-level bootstrap (1000 resamples), cache filled")
    size = sum(f.stat().st_size for f in Path(warm[CACHE]).rglob("*.arrays"))
    print(f"  the cache's entries for this collection: {size / 2 ** 20:.1f} MiB")
    run(args, a.repeat, {CACHE: "off"}, "no bootstrap, MVBENCH_CACHE=off")
    pairs(args, a.repeat, empty_cache)
    os.environ[CACHE] = warm[CACHE]
    print("where the time goes (best of each, in process):")
    phases(root, pred, a.repeat)
    print(conditions())
    for d in caches.glob("empty-*"):
        shutil.rmtree(d, ignore_errors=True)
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
