"""What the newer benchmark scripts share: their common arguments, a work folder, best-of timing."""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if "MVBENCH_CACHE" not in os.environ:      # mvbench's cache of parsed files: the benchmark's own, never the user's
    _CACHE = tempfile.TemporaryDirectory(prefix="mvbench-bench-cache-")
    os.environ["MVBENCH_CACHE"] = _CACHE.name


def arguments(doc: str, argv=None, **sizes: int) -> argparse.Namespace:
    """``--NAME N`` for each of ``sizes`` (its default), ``--repeat`` (3) and ``--keep DIR``."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    for name, default in sizes.items():
        ap.add_argument(f"--{name}", type=int, default=default)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", type=Path, default=None, help="build here and keep it (reused if there)")
    return ap.parse_args(argv)


def work_dir(keep: Path | None):
    """(the folder to build in, its TemporaryDirectory or None): ``keep`` itself when given."""
    tmp = None if keep else tempfile.TemporaryDirectory()
    return (keep or Path(tmp.name)), tmp


def best(fn, repeat: int) -> float:
    """The shortest wall time of ``repeat`` calls of ``fn()``."""
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts)


def best_command(args: list[str], repeat: int, env=None) -> tuple[float, str]:
    """(the shortest wall time of ``repeat`` runs of ``mvbench ARGS``, the last run's stdout)."""
    t, _, out = timed_command(args, repeat, env)
    return t, out


def timed_command(args: list[str], repeat: int, env=None) -> tuple[float, float, str]:
    """(shortest wall time, shortest CPU time (user + sys) of ``repeat`` runs of ``mvbench ARGS``,
    the last run's stdout). On a shared machine the CPU time varies much less than the wall time.
    ``env``: variables to set for the runs (a callable: called before each run for them)."""
    import resource

    walls, cpus, out = [], [], ""
    for _ in range(repeat):
        extra = env() if callable(env) else (env or {})
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "mvbench", *map(str, args)], capture_output=True, text=True,
                           env={**os.environ, **extra} if extra else None)
        walls.append(time.perf_counter() - t)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        if r.returncode != 0:
            raise SystemExit(f"mvbench {' '.join(map(str, args))} failed:\n{r.stderr}")
        out = r.stdout
    return min(walls), min(cpus), out
