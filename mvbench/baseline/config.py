"""The baseline's named configs and their validation: the one place where its defaults live.

numpy only (no torch): the click layer reads :data:`CONFIGS` for its choices and help texts.
"""
from __future__ import annotations

from copy import deepcopy

import numpy as np

from mvbench.baseline.cardboard import DEPTH_MODES, parse_height
from mvbench.baseline.targets import LOSS_NORMS
from mvbench.bounds import check_number  # noqa: F401  (re-exported: the baseline's checks use it)
from mvbench.errors import UsageError
from mvbench.views.standing import METHODS

#: The configs' pitch and oracle jitter are in pixels of an image of this many rows; they are
#: scaled to each dataset's image height.
REFERENCE_ROWS = 1080

_COMMON = {
    "pillar": 0.1, "z_range": [0.0, 2.0], "max_points": 32, "sample_rate": 0.3, "depth": "rows",
    "height": "box", "appearance": True, "standing": "learned",
    "boxes": "oracle", "noise": {"jitter": 4.0, "miss": 0.1, "false": 0.05}, "min_score": 0.3,
    "layers": [3, 5, 5], "wd": 5e-3, "sigma": 2 ** 0.5, "kernel": 17, "loss_norm": "centernet",
    "nms": 7, "refine": True, "coverage": False, "val_fraction": 0.1, "thresholds": [round(t, 2) for t in np.arange(0.2, 0.96, 0.05)],
}

#: Named configs. 'paper': the authors' sizes (every box pixel, 64/128/256 channels,
#: 40 epochs, batch 1, Adam 2e-4, 10 cm pillars). 'cpu': boxes sampled on a lattice of 4 pixels
#: of a 1080-row image (``pitch``; scaled to the dataset's image height, at least 1 pixel),
#: 20 cm pillars (Gaussian sigma 1 cell, 3 x 3 peak window: the same 0.6 m as 7 x 7 at 10 cm),
#: shallower blocks and a higher learning rate, so that an epoch over Wildtrack takes a couple
#: of minutes on two shared cores. 'tiny': for tests and the demo.
CONFIGS: dict[str, dict] = {
    "paper": {**_COMMON, "name": "paper", "pitch": 1.0, "pfn": 64, "blocks": [64, 128, 256], "up": 128,
              "head": 128, "epochs": 40, "batch": 1, "lr": 2e-4},
    "cpu": {**_COMMON, "name": "cpu", "pitch": 4.0, "pillar": 0.2, "sigma": 1.0, "kernel": 9, "nms": 3,
            "pfn": 32, "blocks": [32, 64, 128], "layers": [2, 3, 3], "up": 32, "head": 32, "epochs": 6,
            "batch": 2, "lr": 1e-3},
    "tiny": {**_COMMON, "name": "tiny", "pitch": 4.0, "pillar": 0.2, "sigma": 1.0, "kernel": 9, "nms": 3,
             "pfn": 16, "blocks": [16, 32, 64], "layers": [1, 2, 2], "up": 16, "head": 16, "epochs": 3,
             "batch": 2, "lr": 2e-3},
}
DEFAULT_CONFIG = "cpu"

# key -> (lowest, highest, lowest allowed, highest allowed): the numbers a config may hold
# (upper bounds keep the work and memory finite: a config read from a damaged checkpoint must
# not ask for a billion-cell kernel)
_RANGES = {
    "epochs": (1, 10**6, True, True), "batch": (1, 4096, True, True), "lr": (0, None, False, True),
    "wd": (0, None, True, True), "pillar": (0.01, 100, True, True), "max_points": (1, 10**5, True, True),
    "pitch": (0, None, False, True), "sigma": (0, None, False, True), "kernel": (1, 1001, True, True),
    "nms": (1, 1001, True, True), "min_score": (0, 1, True, True), "val_fraction": (0, 1, False, False),
    "pfn": (1, 4096, True, True), "up": (1, 4096, True, True), "head": (1, 4096, True, True),
}
_INTEGERS = ("epochs", "batch", "max_points", "kernel", "nms", "pfn", "up", "head")
_FLAGS = ("appearance", "refine", "coverage")
_NOISE_RANGES = {"jitter": (0, None), "miss": (0, 1), "false": (0, 1)}


def make_config(name: str = DEFAULT_CONFIG, **overrides) -> dict:
    """A named config with overrides (None values are ignored); validates every choice and number."""
    if not isinstance(name, str) or name not in CONFIGS:
        raise UsageError(f"unknown config {name!r}", hint="use " + ", ".join(CONFIGS))
    cfg = deepcopy(CONFIGS[name])
    for k, v in overrides.items():
        if v is None:
            continue
        if k not in cfg:
            raise UsageError(f"unknown config key {k!r}")
        cfg[k] = dict(cfg[k], **v) if isinstance(cfg[k], dict) and isinstance(v, dict) else v
    check_config(cfg)
    return cfg


def check_config(cfg: dict) -> None:
    """UsageError for a config (from a table, overrides or a checkpoint) that cannot run."""
    if not isinstance(cfg.get("name"), str) or cfg["name"] not in CONFIGS:
        raise UsageError(f"unknown config {cfg.get('name')!r}", hint="use " + ", ".join(CONFIGS))
    if not isinstance(cfg["noise"], dict):
        raise UsageError(f"the box noise must be a mapping of jitter, miss, false, got {cfg['noise']!r}")
    if cfg["standing"] not in METHODS:
        raise UsageError(f"unknown standing-point method {cfg['standing']!r}", hint="use " + ", ".join(METHODS))
    parse_height(cfg["height"])
    if isinstance(cfg["sample_rate"], bool) or not isinstance(cfg["sample_rate"], (int, float)) \
            or not 0 < float(cfg["sample_rate"]) <= 1:
        raise UsageError(f"--sample-rate must be in (0, 1], got {cfg['sample_rate']}")
    if cfg["depth"] not in DEPTH_MODES:
        raise UsageError(f"unknown depth mode {cfg['depth']!r}", hint="use " + " or ".join(DEPTH_MODES))
    if cfg["loss_norm"] not in LOSS_NORMS:
        raise UsageError(f"unknown loss normalisation {cfg['loss_norm']!r}", hint="use " + " or ".join(LOSS_NORMS))
    for key, (lo, hi, lo_ok, hi_ok) in _RANGES.items():
        check_number(key, cfg[key], lo, hi, lo_ok, hi_ok, integer=key in _INTEGERS)
    for key, (lo, hi) in _NOISE_RANGES.items():
        check_number(f"--{key}", cfg["noise"].get(key), lo, hi)
    if not isinstance(cfg["boxes"], str) or not cfg["boxes"]:
        raise UsageError(f"--boxes must be oracle, classical or a detections file, got {cfg['boxes']!r}")
    _check_lists(cfg)
    for key in _FLAGS:
        if not isinstance(cfg[key], bool):
            raise UsageError(f"{key} must be true or false, got {cfg[key]!r}")


def _check_lists(cfg: dict) -> None:
    """The list-valued fields: thresholds, the z range, the backbone's blocks and layers."""
    def numbers(key, n=None):
        v = cfg[key]
        if not isinstance(v, (list, tuple)) or not v or (n is not None and len(v) != n):
            raise UsageError(f"{key} must be a list of {n or 'one or more'} numbers, got {v!r}")
        return v
    for t in numbers("thresholds"):
        check_number("threshold", t, 0, 1)
    z0, z1 = (check_number("z_range", z, -100, 100) for z in numbers("z_range", 2))
    if not z0 < z1:
        raise UsageError(f"z_range must be increasing, got {cfg['z_range']!r}")
    blocks = numbers("blocks")
    for c in blocks:
        check_number("blocks", c, 1, 4096, integer=True)
    for n in numbers("layers", len(blocks)):
        check_number("layers", n, 1, 100, integer=True)
