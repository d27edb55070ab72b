"""What a leaderboard record's counts give: the metric table's formulas applied to a result's
verified counts, to check the metrics it records (an edited number is refused) and to derive
those it lacks (a metric added to the table after the record was written)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mvbench.errors import FormatError
from mvbench.evaluation.metrics import DENOMINATOR_WORDS, metric_table

#: metrics may be written rounded; a value further than this (percentage points) from what the
#: counts give is an inconsistent (edited) result
TOLERANCE = 0.006


def record_metric(entry, cnt: dict) -> float | None:
    """A detection metric from a record's counts (None: undefined, or it needs counts a record
    does not hold, such as MODP's sum of similarities)."""
    if not set(entry.needs) <= set(cnt):
        return None
    v = float(entry.formula({k: float(cnt[k]) for k in entry.needs}))
    return v if math.isfinite(v) else None


def check_metrics(name: str, met: dict, cnt: dict, compat: str, path: Path) -> None:
    """Every metric the record holds follows from its counts (those the counts give) or, where
    the counts cannot give it (MODP), is defined exactly when its denominator is not 0 and lies
    in its bounds."""
    for entry in metric_table("detection"):
        k = entry.name
        if k not in met:
            continue
        if set(entry.needs) <= set(cnt):
            e = record_metric(entry, cnt)
            if e is None or met[k] is None:
                if met[k] is None and e is not None and not (compat == "pyeval" and e <= 0):
                    raise FormatError(f"method {name!r}: {k} is null but its counts give {e:.4f}", path)
                continue
            ok = abs(met[k] - e) <= TOLERANCE
            if compat == "pyeval" and e <= 0:  # the Python reference clamps non-positive results to 0
                ok = ok or abs(met[k]) <= TOLERANCE
            if not ok:
                raise FormatError(f"method {name!r}: {k} is {met[k]:.4f} but its counts give {e:.4f} "
                                  "(edited by hand?)", path, hint="re-run `mvbench eval --json`")
            continue
        denominator = cnt.get(entry.denominator, 0) if entry.denominator else 0
        lo, hi = entry.bounds
        if met[k] is None:
            if denominator:
                raise FormatError(f"method {name!r}: {k} is null although there are {denominator} "
                                  f"{DENOMINATOR_WORDS.get(entry.denominator, entry.denominator)}", path)
        elif (lo is not None and met[k] < lo) or (hi is not None and met[k] > hi + TOLERANCE):
            raise FormatError(f"method {name!r}: {k} {met[k]} is outside {_g(lo)}..{_g(hi)}", path)


def _g(v) -> str:
    return "" if v is None else f"{v:g}"


#: the tracking metrics a tracking run must hold and its counts must give (the boards rank by them)
DERIVED_REQUIRED = ("MOTA", "IDF1")

def check_track_metrics(m: dict, path: Path) -> None:
    """Every tracking metric of the metric table that the method's counts give (MOTA and IDF1
    always; the others where recorded) equals what they give."""
    c, met, lack = m["counts"], m["metrics"], f"method {m['name']!r}: counts lack the CLEAR / identity totals"
    for entry in metric_table("tracking"):
        k, v = entry.name, None
        if set(entry.needs) <= set(c) and all(isinstance(c[n], (int, float)) for n in entry.needs):
            with np.errstate(all="ignore"):
                v = float(entry.formula({n: float(c[n]) for n in entry.needs}))
        if v is None or not math.isfinite(v) or (k not in DERIVED_REQUIRED and met.get(k) is None):
            if k in DERIVED_REQUIRED:
                raise FormatError(lack, path)
            continue
        got = met.get(k)
        if not isinstance(got, (int, float)) or isinstance(got, bool) or not math.isclose(got, v, abs_tol=TOLERANCE):
            raise FormatError(f"method {m['name']!r}: {k} is {got!r} but its counts give {v:.4f} (edited by hand?)", path)
