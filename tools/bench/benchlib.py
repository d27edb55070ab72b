"""What the benchmark scripts share: their common arguments, a work folder, best-of timing, and
the environment their timed ``mvbench`` commands run in.

Importing this module puts the checkout it lies in first on ``sys.path``, and every timed
command runs in that checkout's folder with it first on ``PYTHONPATH`` (``python -m`` puts the
working directory before ``PYTHONPATH``): the code measured, in process and as a command, is the
code beside the script, whatever the working directory or an installed copy of mvbench (an
editable install points at another checkout). Paths given to the commands must therefore be
absolute (``--keep`` is made so). The commands run with a bytecode
cache (``PYTHONPYCACHEPREFIX``, under the system's temporary folder), as an installed package
has its ``.pyc`` files, and one untimed run of each command line before its first timed ones writes it: a shell that sets
``PYTHONDONTWRITEBYTECODE`` would otherwise recompile every module of mvbench on each run
(0.1-0.25 s here). ``compile_each_run(True)`` (the scripts' ``--compile``) times them as the
environment has it instead.
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

if "MVBENCH_CACHE" not in os.environ:      # mvbench's cache of parsed files: the benchmark's own, never the user's
    _CACHE = tempfile.TemporaryDirectory(prefix="mvbench-bench-cache-")
    os.environ["MVBENCH_CACHE"] = _CACHE.name
REPO = Path(__file__).resolve().parents[2]
if sys.path[:1] != [str(REPO)]:
    sys.path[:] = [str(REPO)] + [p for p in sys.path if p != str(REPO)]
_SETTINGS = {"cache": True, "warmed": set()}


def compile_each_run(on: bool) -> None:
    """Time the commands without the bytecode cache (as the environment has it) when ``on``."""
    _SETTINGS["cache"] = not on


def child_env(repo: Path = REPO) -> dict:
    """The environment of a timed command (see the module docstring): ``repo``'s code first."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(repo)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    if _SETTINGS["cache"]:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = str(Path(tempfile.gettempdir()) / "mvbench-bench-pycache")
    return env


def conditions() -> str:
    """One line saying how the commands were timed, how loaded the machine was and how fast it
    ran just then (:func:`machine_speed`)."""
    how = "bytecode cached" if _SETTINGS["cache"] else "compiled on each run (--compile)"
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    return (f"(commands: {how}; load average {load} on {os.cpu_count()} cores; machine speed: the fixed "
            f"workload {machine_speed():.3f} s)")


def machine_speed(repeat: int = 5) -> float:
    """The best of ``repeat`` runs of one fixed single-core workload (JSON decoding, a numpy
    sort, a Python loop), in seconds: the same work every time, so its time says how fast the
    machine ran in that minute (a shared machine's speed drifts by tens of percent), and
    figures printed beside it compare across runs in proportion to it."""
    import json

    import numpy as np

    doc = json.dumps([{"id": i, "xy": [i * 0.5, i * 0.25], "views": [{"v": v, "box": [1, 2, 3, 4]} for v in range(6)]}
                      for i in range(3000)])
    a = np.random.default_rng(0).random(300_000)

    def work():
        json.loads(doc)
        np.sort(a)
        sum(i * i for i in range(200_000))
    return best(work, repeat)


def arguments(doc: str, argv=None, **sizes: int) -> argparse.Namespace:
    """``--NAME N`` for each of ``sizes`` (its default), ``--repeat`` (3) and ``--keep DIR``."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    for name, default in sizes.items():
        ap.add_argument(f"--{name}", type=int, default=default)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", type=lambda v: Path(v).resolve(), default=None,
                    help="build here and keep it (reused if there)")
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
    ``env``: variables to set for the runs (a callable: called before each run, the untimed one too)."""
    walls, cpus, out = run_timed([sys.executable, "-m", "mvbench", *map(str, args)], repeat, env=env)
    return min(walls), min(cpus), out


def time_cmd(args: list[str], repeat: int) -> tuple[float, float, float]:
    """(best wall, median wall, best CPU time) of ``repeat`` runs of the command line ``args``."""
    walls, cpus, _ = run_timed(args, repeat)
    return min(walls), statistics.median(walls), min(cpus)


def run_timed(args: list[str], repeat: int, repo: Path = REPO, env=None) -> tuple[list, list, str]:
    """(wall times, CPU times (user + sys), the last run's stdout) of ``repeat`` runs of the
    command line ``args`` in :func:`child_env` (``repo``'s code) plus ``env`` (variables, or a
    callable giving them before each run), after one untimed run the first time it is timed."""
    import resource

    walls, cpus, out, base = [], [], "", child_env(repo)
    key = (str(repo), *map(str, args))
    warm = key not in _SETTINGS["warmed"]
    _SETTINGS["warmed"].add(key)
    for k in range(repeat + (1 if warm else 0)):
        extra = env() if callable(env) else (env or {})
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        r = subprocess.run(args, capture_output=True, text=True, env={**base, **extra}, cwd=repo)
        wall = time.perf_counter() - t
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if r.returncode != 0:
            raise SystemExit(f"command failed: {' '.join(map(str, args))}\n{r.stderr}")
        if warm and k == 0:
            continue
        walls.append(wall)
        cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
        out = r.stdout
    return walls, cpus, out
