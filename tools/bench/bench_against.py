"""The whole commands of two checkouts side by side: the reference (``--against DIR``, another
checkout of mvbench, e.g. the main branch's worktree) and this one, run in alternating pairs
(the machine's speed drifts by tens of percent from minute to minute, more than most changes),
on the data of bench_track.py (5 000 frames x 30 tracks, CSV) and bench_eval.py (150 000 points,
field format, and its scored file):

- track:  ``mvbench eval PRED --track --gt GT --bootstrap 0``
- scored: ``mvbench eval SCORED --gt GT --score-column 4 --quiet --bootstrap 0``
- strict: ``mvbench eval PRED --gt GT --quiet --bootstrap 0``
- collection (only when named in ``--only``: it builds bench_collection.py's 53-sequence
  collection first): ``mvbench eval PRED --root COLLECTION --split all --bootstrap 0``, each run
  with an empty cache of its own (the first run on a collection: every annotation file parsed)

Prints each one's best and median wall and CPU time over ``--repeat`` pairs, the median of the
pairs' CPU ratios, and whether the two printed the same. Both run as benchlib.py says (bytecode
cached after one untimed run; ``--compile``: as the environment has it).

Usage: python tools/bench/bench_against.py --against /path/to/main [--repeat 6] [--only track,scored,strict,collection]
       [--compile]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from benchlib import REPO, compile_each_run, conditions, run_timed

import bench_collection
import bench_eval
import bench_track


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", type=Path, required=True, help="the reference checkout")
    ap.add_argument("--repeat", type=int, default=6)
    ap.add_argument("--only", default="track,scored,strict")
    ap.add_argument("--compile", action="store_true", help="time the commands without a bytecode cache")
    a = ap.parse_args(argv)
    compile_each_run(a.compile)
    from mvbench.tracking.files import write_tracks

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        gt, pred = bench_track.make(5000, 30)
        write_tracks(gt, d / "gt.csv")
        write_tracks(pred, d / "pred.csv")
        dgt, dpred = bench_eval.make_files(d, 5000, 30)
        scored = bench_eval.make_scored(d, dpred)
        commands = {"track": ["eval", d / "pred.csv", "--track", "--gt", d / "gt.csv", "--bootstrap", "0"],
                    "scored": ["eval", scored, "--gt", dgt, "--score-column", "4", "--quiet", "--bootstrap", "0"],
                    "strict": ["eval", dpred, "--gt", dgt, "--quiet", "--bootstrap", "0"]}
        env = {name: None for name in commands}
        if "collection" in a.only.split(","):
            root, cpred = d / "collection", d / "collection.csv"
            bench_collection.build(root, 53, 113, 25)
            bench_collection.predictions(root, cpred)
            commands["collection"] = ["eval", cpred, "--root", root, "--split", "all", "--bootstrap", "0"]
            env["collection"] = lambda: {bench_collection.CACHE: tempfile.mkdtemp(prefix="cache-", dir=d)}
        for name in a.only.split(","):
            args = [sys.executable, "-m", "mvbench", *map(str, commands[name])]
            runs = {REPO: ([], [], ""), a.against: ([], [], "")}
            for _ in range(a.repeat):
                for repo in (a.against, REPO):
                    w, c, out = run_timed(args, 1, repo, env[name])
                    runs[repo][0].extend(w)
                    runs[repo][1].extend(c)
                    runs[repo] = (runs[repo][0], runs[repo][1], out)
            for label, repo in (("reference", a.against), ("this checkout", REPO)):
                w, c, _ = runs[repo]
                print(f"{name:<7} {label:<14} wall best {min(w):.3f} s, median {statistics.median(w):.3f} s; "
                      f"CPU best {min(c):.3f} s, median {statistics.median(c):.3f} s")
            ratio = statistics.median(x / y for x, y in zip(runs[REPO][1], runs[a.against][1]))
            print(f"{name:<7} CPU ratio this / reference, median of the pairs: {ratio:.2f}; same output: "
                  f"{'yes' if runs[REPO][2] == runs[a.against][2] else 'NO'}")
    print(conditions())


if __name__ == "__main__":
    main()
