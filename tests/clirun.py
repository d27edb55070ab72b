"""Run ``mvbench`` in process as a user would (``mvbench.cli.main``) and return its exit status."""
from __future__ import annotations

from mvbench.cli import main


def run(argv) -> int:
    """The exit status of ``mvbench ARGV`` (0 when it returns normally)."""
    try:
        main([str(a) for a in argv])
    except SystemExit as e:
        return e.code
    return 0


def one_line_error(*args) -> str:
    """``mvbench ARGS`` in a subprocess: it must exit 2 with one stderr line and no traceback;
    that line."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "mvbench", *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]
