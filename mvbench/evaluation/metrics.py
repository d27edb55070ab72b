"""CLEAR MOD metrics from pooled counts, in percent, with each reference's edge-case rules.

All functions take numpy arrays (or scalars) of totals so that the bootstrap can evaluate
thousands of resamples at once. ``sim`` is the pooled sum over matches of (1 - d / radius).
"""
from __future__ import annotations

import numpy as np

METRICS = ("MODA", "MODP", "precision", "recall")
COMPAT_MODES = ("strict", "pyeval", "matlab")


def _div(a, b):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return a / b


def clear_mod(tp, fp, fn, n_gt, sim, compat: str = "strict") -> dict[str, np.ndarray]:
    """MODA, MODP, precision, recall (percent) from totals, by the rules of ``compat``.

    - strict: undefined values are NaN (never a silent 0); MODA may be negative (or -inf when
      there is no GT but there are false positives).
    - pyeval: any value that is not > 0 (negative, NaN) becomes 0.
    - matlab: NaN becomes 0; negative and -inf MODA are kept.
    """
    moda = 100.0 * (1.0 - _div(np.asarray(fn) + np.asarray(fp), n_gt))
    modp = 100.0 * _div(sim, tp)
    prec = 100.0 * _div(tp, np.asarray(tp) + np.asarray(fp))
    rec = 100.0 * _div(tp, n_gt)
    out = {"MODA": moda, "MODP": modp, "precision": prec, "recall": rec}
    if compat == "pyeval":
        out = {k: np.where(v > 0, v, 0.0) for k, v in out.items()}
    elif compat == "matlab":
        out = {k: np.where(np.isnan(v), 0.0, v) for k, v in out.items()}
    elif compat != "strict":
        raise ValueError(f"unknown compat mode {compat!r}")
    return out
