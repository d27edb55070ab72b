"""The one metric table: every number mvbench reports, its formula from counts, its format, the
rule that leaves it undefined, and its task (detection or tracking).

Every report (terminal table, JSON, CSV), the bootstrap intervals, the leaderboard's validation,
collection and rendering, and tracking's scores read this table; nothing else lists metric
names. ``METRICS`` (detection) and ``TRACK_METRICS`` (tracking) are live views of it, so an
entry added here, or by :func:`register_metric`, reaches all of them (docs/architecture.md,
"Add a metric").

Counts. A detection formula reads the totals ``TP``, ``FP``, ``FN``, ``N_gt`` and ``sim`` (the
sum over matches of 1 - d / radius) as numpy arrays or scalars, so that the bootstrap evaluates
thousands of resamples at once. A tracking formula reads :func:`tracking_counts`' names: the
CLEAR MOT totals of py-motmetrics (``num_objects``, ``num_misses``, ...), the identity totals
(``IDTP``), the id-free detection matching (``det_TP``, ``det_FP``, ``det_FN``, ``det_sim``),
HOTA's averages (``hota_HOTA``, ...) and the ``radius``. Tracking's MODA, MODP, precision and
recall are the detection formulas applied to those counts.

Undefined values. In strict mode a ratio whose denominator (``Metric.denominator``) is zero is
undefined: NaN inside, ``null`` in JSON, a note naming why; never a silent 0. MODA and MOTA are
-inf when there are false positives but no GT. The compat modes change that afterwards
(:func:`apply_compat`).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Callable

import numpy as np

COMPAT_MODES = ("strict", "pyeval", "matlab")

#: why a ratio is undefined, by the count in its denominator (the notes of ``mvbench eval``)
UNDEFINED_BECAUSE = {"N_gt": "no GT", "TP": "no matches", "N_pred": "no predictions",
                     "num_objects": "no GT", "num_predictions": "no predictions",
                     "num_detections": "no matches", "det_TP": "no matches"}
#: what the denominator counts, for the leaderboard's "null although there are N ..." check
DENOMINATOR_WORDS = {"N_gt": "GT points", "TP": "matches", "N_pred": "predictions"}


@dataclass(frozen=True)
class Metric:
    """One reported number.

    ``formula(counts)`` gives it from counts (see the module docstring; None: computed by its
    own module, e.g. HOTA's averages arrive as counts). ``needs``: the counts it reads (the
    leaderboard derives a metric a record lacks when the record holds them). ``denominator``:
    the count whose zero leaves it undefined. ``bounds``: the range a valid value lies in.
    ``kind``: 'percent', 'metres' or 'count' (counts get no interval). Flags: ``table`` (a
    terminal column), ``ci`` (a bootstrap interval), ``ci_shown`` (shown with its interval in
    the tracking table), ``shifted`` (tracking: interval shifted by the resamples' lean),
    ``compared`` (paired comparisons), ``board`` (a leaderboard column). ``required``: records
    written by mvbench 0.1.0 carry it (entries added later are optional there: derived from the
    record's counts where ``needs`` allows, else shown as missing). ``label``: the column header
    (default the name); ``undefined``: why it can be undefined, in words, for the notes (default:
    from the denominator).
    """

    name: str
    task: str
    formula: Callable | None
    needs: tuple[str, ...] = ()
    denominator: str | None = None
    bounds: tuple[float | None, float | None] = (None, None)
    kind: str = "percent"
    fmt: str = ".1f"
    table: bool = True
    ci: bool = True
    ci_shown: bool = False
    shifted: bool = False
    compared: bool = False
    board: bool = True
    required: bool = False
    label: str = ""
    undefined: str = ""

    @property
    def summed(self) -> bool:
        """Tracking: its resamples are weighted sums of the per-frame table (not recomputed)."""
        return self.ci and not self.shifted

    @property
    def title(self) -> str:
        """The column header (``label`` or the name)."""
        return self.label or self.name


def _div(a, b):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return a / b


def _ratio(a, b):
    """a / b where b > 0, else NaN (a ratio of counts without a denominator is undefined)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b > 0, a / np.where(b > 0, b, 1), np.nan)


def _accuracy(errors, n_gt):
    """100 (1 - errors / GT): -inf for errors without GT, NaN for 0 / 0 (MODA, MOTA)."""
    return 100.0 * (1.0 - _div(errors, n_gt))


# ---- detection: totals TP, FP, FN, N_gt, sim ------------------------------------------------
def _moda(c):
    return _accuracy(np.asarray(c["FN"]) + np.asarray(c["FP"]), c["N_gt"])


def _modp(c):
    return 100.0 * _div(c["sim"], c["TP"])


def _precision(c):
    return 100.0 * _div(c["TP"], np.asarray(c["TP"]) + np.asarray(c["FP"]))


def _recall(c):
    return 100.0 * _div(c["TP"], c["N_gt"])


def _det(name, formula, needs, denominator, bounds, **kw) -> Metric:
    return Metric(name, "detection", formula, needs, denominator, bounds, required=True, **kw)


# ---- tracking: tracking_counts() ------------------------------------------------------------
def _as_detection(c, clear: bool) -> dict:
    """Tracking counts as detection totals: the CLEAR matches (precision, recall) or the id-free
    detection matching (MODA, MODP)."""
    names = ({"TP": "num_detections", "FP": "num_false_positives", "N_gt": "num_objects"} if clear else
             {"TP": "det_TP", "FP": "det_FP", "FN": "det_FN", "N_gt": "num_objects", "sim": "det_sim"})
    return {k: c[v] for k, v in names.items() if v in c}


def _motp_m(c):
    return _ratio(c["dist_sum"], c["num_detections"])


def _trk(name, formula, needs=(), denominator=None, **kw) -> Metric:
    return Metric(name, "tracking", formula, tuple(needs), denominator, required=True, board=False, **kw)


def _count(key: str):
    return lambda c: c[key]


def _hota_part(key: str):
    return lambda c: 100 * np.asarray(c["hota_" + key], np.float64)


#: The table, in report order. Append an entry to add a metric (docs/architecture.md).
METRIC_TABLE: list[Metric] = [
    _det("MODA", _moda, ("FN", "FP", "N_gt"), "N_gt", (None, 100.0)),
    _det("MODP", _modp, ("sim", "TP"), "TP", (0.0, 100.0)),
    _det("precision", _precision, ("TP", "FP"), "N_pred", (0.0, 100.0)),
    _det("recall", _recall, ("TP", "N_gt"), "N_gt", (0.0, 100.0)),
    _trk("MOTA", lambda c: _accuracy(np.asarray(c["num_misses"]) + np.asarray(c["num_switches"])
                                     + np.asarray(c["num_false_positives"]), c["num_objects"]),
         ("num_misses", "num_switches", "num_false_positives", "num_objects"), "num_objects",
         ci_shown=True, compared=True),
    _trk("MOTP", lambda c: 100 * (1 - _motp_m(c) / c["radius"]), ("dist_sum", "num_detections", "radius"),
         "num_detections"),
    _trk("MOTP_m", _motp_m, ("dist_sum", "num_detections"), "num_detections", kind="metres", fmt=".3f",
         table=False),
    _trk("IDF1", lambda c: 100 * _ratio(2 * np.asarray(c["IDTP"]), np.asarray(c["num_objects"])
                                        + np.asarray(c["num_predictions"])),
         ("IDTP", "num_objects", "num_predictions"), "num_objects", ci_shown=True, shifted=True, compared=True),
    _trk("IDP", lambda c: 100 * _ratio(c["IDTP"], c["num_predictions"]), ("IDTP", "num_predictions"),
         "num_predictions", shifted=True),
    _trk("IDR", lambda c: 100 * _ratio(c["IDTP"], c["num_objects"]), ("IDTP", "num_objects"), "num_objects",
         shifted=True),
    _trk("IDSW", _count("num_switches"), ("num_switches",), kind="count", ci=False),
    _trk("Frag", _count("num_fragmentations"), ("num_fragmentations",), kind="count", ci=False),
    _trk("MT", _count("mostly_tracked"), ("mostly_tracked",), kind="count", ci=False),
    _trk("PT", _count("partially_tracked"), ("partially_tracked",), kind="count", ci=False),
    _trk("ML", _count("mostly_lost"), ("mostly_lost",), kind="count", ci=False),
    _trk("HOTA", _hota_part("HOTA"), ("hota_HOTA",), ci_shown=True, shifted=True, compared=True),
    _trk("DetA", _hota_part("DetA"), ("hota_DetA",), shifted=True),
    _trk("AssA", _hota_part("AssA"), ("hota_AssA",), shifted=True),
    _trk("LocA", _hota_part("LocA"), ("hota_LocA",), shifted=True),
    _trk("MODA", lambda c: _moda(_as_detection(c, False)), ("det_FN", "det_FP", "num_objects"), "num_objects"),
    _trk("MODP", lambda c: 100 * _ratio(c["det_sim"], c["det_TP"]), ("det_sim", "det_TP"), "det_TP"),
    _trk("precision", lambda c: _precision(_as_detection(c, True)), ("num_detections", "num_false_positives"),
         "num_predictions", table=False),
    _trk("recall", lambda c: _recall(_as_detection(c, True)), ("num_detections", "num_objects"), "num_objects",
         table=False),
]


def metric_table(task: str = "detection") -> list[Metric]:
    """The entries of one task ('detection' or 'tracking'), in report order."""
    if task not in ("detection", "tracking"):
        raise ValueError(f"unknown task {task!r}")
    return [m for m in METRIC_TABLE if m.task == task]


def metric(name: str, task: str = "detection") -> Metric:
    """The entry named ``name`` of ``task`` (KeyError naming the known ones)."""
    for m in metric_table(task):
        if m.name == name:
            return m
    raise KeyError(f"no {task} metric {name!r}; known: {', '.join(m.name for m in metric_table(task))}")


def register_metric(m: Metric) -> None:
    """Add an entry (appended: it comes after the built-in ones in every report)."""
    if any(x.name == m.name and x.task == m.task for x in METRIC_TABLE):
        raise ValueError(f"{m.task} metric {m.name!r} is already in the table")
    METRIC_TABLE.append(m)


def unregister_metric(name: str, task: str = "detection") -> None:
    """Remove an entry added by :func:`register_metric`."""
    METRIC_TABLE.remove(metric(name, task))


class MetricNames(Sequence):
    """The names of the entries of one task that pass ``flag`` (a live view of the table)."""

    def __init__(self, task: str, flag: str | None = None):
        self._task, self._flag = task, flag

    def _names(self) -> tuple[str, ...]:
        return tuple(m.name for m in metric_table(self._task) if self._flag is None or getattr(m, self._flag))

    def __getitem__(self, i):
        return self._names()[i]

    def __len__(self) -> int:
        return len(self._names())

    def __iter__(self):
        return iter(self._names())

    def __contains__(self, name) -> bool:
        return name in self._names()

    def __eq__(self, other) -> bool:
        return tuple(self) == tuple(other) if isinstance(other, (tuple, list, Sequence)) else NotImplemented

    def __add__(self, other) -> tuple:
        return self._names() + tuple(other)

    def __radd__(self, other) -> tuple:
        return tuple(other) + self._names()

    def __hash__(self) -> int:
        return hash(self._names())

    def __repr__(self) -> str:
        return repr(self._names())


#: the detection metrics (MODA, MODP, precision, recall, then any added entry)
METRICS = MetricNames("detection")
#: the detection metrics that get a bootstrap interval
CI_METRICS = MetricNames("detection", "ci")
#: the detection metrics shown on the leaderboard
BOARD_METRICS = MetricNames("detection", "board")
#: the tracking metrics (the stable keys of docs/tracking.md)
TRACK_METRICS = MetricNames("tracking")


def detection_counts(tp, fp, fn, n_gt, sim) -> dict:
    return {"TP": tp, "FP": fp, "FN": fn, "N_gt": n_gt, "sim": sim}


def apply_compat(values: dict, compat: str) -> dict:
    """The compat modes' rules on strict values: pyeval turns anything not > 0 (negative, NaN)
    into 0; matlab turns NaN into 0 and keeps negative and -inf MODA."""
    if compat == "pyeval":
        return {k: np.where(v > 0, v, 0.0) for k, v in values.items()}
    if compat == "matlab":
        return {k: np.where(np.isnan(v), 0.0, v) for k, v in values.items()}
    if compat != "strict":
        raise ValueError(f"unknown compat mode {compat!r}")
    return values


def clear_mod(tp, fp, fn, n_gt, sim, compat: str = "strict") -> dict[str, np.ndarray]:
    """Every detection metric (percent) from totals, by the rules of ``compat``.

    - strict: undefined values are NaN (never a silent 0); MODA may be negative (or -inf when
      there is no GT but there are false positives).
    - pyeval: any value that is not > 0 (negative, NaN) becomes 0.
    - matlab: NaN becomes 0; negative and -inf MODA are kept.
    """
    if compat not in COMPAT_MODES:
        raise ValueError(f"unknown compat mode {compat!r}")
    c = detection_counts(tp, fp, fn, n_gt, sim)
    return apply_compat({m.name: m.formula(c) for m in metric_table("detection")}, compat)


def undefined_note(m: Metric) -> str:
    """The note a strict evaluation adds when ``m`` is undefined."""
    why = m.undefined or UNDEFINED_BECAUSE.get(m.denominator, f"{m.denominator or 'its denominator'} is 0")
    return f"{m.name} is undefined here ({why})"


def tracking_metrics(counts: dict) -> dict:
    """Every tracking metric from :func:`tracking_counts`-style counts (floats for ratios, ints
    for the count metrics)."""
    out = {}
    for m in metric_table("tracking"):
        v = m.formula(counts)
        out[m.name] = int(v) if m.kind == "count" else float(v)
    return out


def resampled_tracking_metrics(counts: dict, names: Sequence[str]) -> dict:
    """The metrics ``names`` of every resample: ``counts`` hold arrays (one value a resample)."""
    return {n: metric(n, "tracking").formula(counts) for n in names}
