"""mvbench: multiview pedestrian detection datasets, geometry and evaluation, in metres.

Light at import: numpy only. Heavier modules (pandas, scipy) load on first use of the
names below.
"""
from __future__ import annotations

import importlib

from mvbench._version import __version__
from mvbench.errors import MvbenchError, DataError, CalibrationError, FormatError, UsageError
from mvbench.grid import GroundGrid, WILDTRACK_GRID, MULTIVIEWX_GRID

_LAZY = {
    "grid_for": "mvbench.datasets.kinds",
    "Camera": "mvbench.geometry",
    "load_dataset": "mvbench.datasets",
    "Dataset": "mvbench.datasets",
    "Person": "mvbench.datasets",
    "Box": "mvbench.datasets",
    "OutsidePerson": "mvbench.datasets",
    "evaluate": "mvbench.evaluation",
    "EvalResult": "mvbench.evaluation",
    "read_detections": "mvbench.evaluation.files.readers",
    "write_detections": "mvbench.evaluation.files.writers",
}

__all__ = ["__version__", "MvbenchError", "DataError", "CalibrationError", "FormatError",
           "UsageError", "GroundGrid", "WILDTRACK_GRID", "MULTIVIEWX_GRID", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'mvbench' has no attribute {name!r}")
