"""The bounds of numeric options: finite numbers in a range, seeds, bootstrap resamples, block lengths.

Each check returns the value (an int or a float) or raises a one-line UsageError that names the
option and its valid range, so a Python caller and the command line get the same refusal.
"""
from __future__ import annotations

import math

import numpy as np

from mvbench.errors import UsageError

#: the largest seed (numpy's generators and torch both take it)
MAX_SEED = 2 ** 32 - 1
#: the most bootstrap resamples: 1 000 000 keeps a run within seconds and tens of MB per method
#: (each resample stores a few numbers per method and draws one weight per frame)
MAX_BOOTSTRAP = 1_000_000
#: the most resamples of the tracking statistics (each re-scores identities: about 2 ms per resample
#: on the 40 Wildtrack test frames, so 100 000 take minutes)
MAX_TRACK_BOOTSTRAP = 100_000


def check_number(name: str, value, lo=None, hi=None, lo_ok: bool = True, hi_ok: bool = True,
                 integer: bool = False):
    """``value`` as a finite number within the bounds, else a UsageError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise UsageError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise UsageError(f"{name} must be a finite number, got {value!r}")
    if integer and float(value) != int(value):
        raise UsageError(f"{name} must be a whole number, got {value!r}")
    v = int(value) if integer else float(value)
    bad = (lo is not None and (v < lo if lo_ok else v <= lo)) \
        or (hi is not None and (v > hi if hi_ok else v >= hi))
    if bad:
        low = "" if lo is None else f"{'>=' if lo_ok else '>'} {lo}"
        high = "" if hi is None else f"{'<=' if hi_ok else '<'} {hi}"
        raise UsageError(f"{name} must be a finite number {' and '.join(p for p in (low, high) if p)}, got {value!r}")
    return v


def check_seed(seed, name: str = "--seed") -> int:
    """A seed in 0 .. :data:`MAX_SEED`."""
    return check_number(name, seed, 0, MAX_SEED, integer=True)


def check_resamples(n, name: str = "--bootstrap", most: int = MAX_BOOTSTRAP) -> int:
    """A number of bootstrap resamples in 0 .. ``most`` (0: no intervals)."""
    return check_number(name, n, 0, most, integer=True)


def check_block(block, name: str = "--block") -> int:
    """A moving-block length of at least one frame."""
    return check_number(name, block, 1, integer=True)


def check_block_fits(block: int, n_frames: int, name: str = "--block") -> None:
    """Refuse a block of more than one frame that covers every scored frame: each resample would
    be the sequence itself and the interval would collapse to the point estimate."""
    if block > 1 and block >= n_frames:
        raise UsageError(f"{name} {block} covers all {n_frames} scored frames: every resample would be the "
                         "whole sequence and the confidence interval would have zero width",
                         hint=f"use a block shorter than {n_frames} frames")
