"""The oracles of the exactness tests: tracking (py-motmetrics, TrackEval's HOTA) and the nuScenes devkit.

Missing tracking oracles are a failure, not a skip: those tests are the proof that mvbench's
metrics equal the field's libraries. The nuScenes devkit pins numpy < 2 and runs in its own
interpreter ($MVBENCH_NUSCENES_PYTHON): unset, its tests skip with the install line, unless
``MVBENCH_REQUIRE_NUSCENES=1`` (CI's main job) makes that a failure. Only the minimum-versions
job of .ci/run, which installs the core dependencies alone, sets ``MVBENCH_NO_ORACLES=1`` and
skips them all.
"""
from __future__ import annotations

import importlib
import os

import pytest

INSTALL = {"motmetrics": 'pip install "motmetrics>=1.4" (in the test extra)',
           "trackeval.metrics.hota": "pip install --no-deps trackeval==1.3.0"}


def oracle(module: str):
    """Import an oracle module; skip when MVBENCH_NO_ORACLES=1, else fail loudly if absent."""
    if os.environ.get("MVBENCH_NO_ORACLES") == "1":
        pytest.skip(f"MVBENCH_NO_ORACLES=1: oracle {module} not used in this job", allow_module_level=True)
    try:
        return importlib.import_module(module)
    except ImportError:
        pytest.fail(f"{module} is a tracking oracle and is not installed: {INSTALL.get(module, 'install it')}", pytrace=False)


#: The nuScenes devkit needs numpy < 2, so it lives in its own interpreter, never in mvbench's.
NUSCENES_INSTALL = ("python3 -m venv .venv-nusc && .venv-nusc/bin/pip install nuscenes-devkit==1.2.0 'numpy<2'; "
                    "export MVBENCH_NUSCENES_PYTHON=$PWD/.venv-nusc/bin/python")


def nuscenes_python() -> str:
    """The interpreter of $MVBENCH_NUSCENES_PYTHON (one with nuscenes-devkit); skip when unset or when
    MVBENCH_NO_ORACLES=1, but fail when MVBENCH_REQUIRE_NUSCENES=1 (CI's main job sets both variables)."""
    if os.environ.get("MVBENCH_NO_ORACLES") == "1":
        pytest.skip("MVBENCH_NO_ORACLES=1: the nuScenes devkit oracle is not used in this job")
    exe = os.environ.get("MVBENCH_NUSCENES_PYTHON")
    if not exe or not os.access(exe, os.X_OK):
        msg = ("the nuScenes devkit oracle needs MVBENCH_NUSCENES_PYTHON, an interpreter with nuscenes-devkit "
               f"({'unset' if not exe else repr(exe) + ' is not executable'}): {NUSCENES_INSTALL}")
        if os.environ.get("MVBENCH_REQUIRE_NUSCENES") == "1":
            pytest.fail(msg + " (MVBENCH_REQUIRE_NUSCENES=1)", pytrace=False)
        pytest.skip(msg)
    return exe
