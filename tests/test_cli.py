import subprocess
import sys

import mvbench
from mvbench.cli import COMMANDS


def _run(*args):
    return subprocess.run([sys.executable, "-m", "mvbench", *args], capture_output=True, text=True)


def test_version():
    res = _run("--version")
    assert res.returncode == 0 and mvbench.__version__ in res.stdout


def test_help_lists_every_command():
    res = _run("--help")
    assert res.returncode == 0
    for name in COMMANDS:
        assert name in res.stdout


def test_every_registered_command_has_help():
    for name in COMMANDS:
        res = _run(name, "--help")
        assert res.returncode == 0, (name, res.stderr)
        assert "Usage" in res.stdout, name


def test_import_pulls_in_no_heavy_library():
    code = ("import sys, mvbench; heavy = [m for m in ('torch', 'cv2', 'matplotlib', 'pandas', 'scipy') "
            "if m in sys.modules]; print(heavy)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.strip() == "[]", res.stdout + res.stderr


def test_unknown_command_exits_2():
    res = _run("frobnicate")
    assert res.returncode == 2 and "frobnicate" in res.stderr
