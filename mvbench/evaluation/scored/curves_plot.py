"""Threshold curves of scored methods in one PNG: MODA against threshold, and precision-recall (matplotlib, lazy)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mvbench.extras import figure_png, pyplot


def _per_method(value, name: str):
    """A threshold given for all methods (number or None) or per method (dict name -> number)."""
    return value.get(name) if isinstance(value, dict) else value


def plot_curves(curves: dict, protocol_t, oracle_t, path: str | Path, force: bool = False) -> Path:
    """Write a PNG: left, strict MODA against the score threshold; right, precision against recall.

    ``curves`` maps a method name to its :class:`~mvbench.evaluation.scored.ap.ThresholdCurve`.
    ``protocol_t`` and ``oracle_t`` (a number, None, or a dict name -> number) are marked on
    each method's curves: a filled circle at the protocol's threshold, an open diamond at the
    oracle's (the best MODA on the scored frames, not a result).
    """
    from mvbench.errors import UsageError
    from mvbench.fileio import check_writable, is_stdout, write_bytes

    if not curves:
        raise UsageError("nothing to plot: no scored methods")
    if not is_stdout(path):
        check_writable(path, force)               # before the slow import and drawing
    plt = pyplot()

    fig, (ax_m, ax_pr) = plt.subplots(1, 2, figsize=(11, 4.6))
    for i, (name, c) in enumerate(curves.items()):
        color = f"C{i % 10}"
        m = c.metrics()
        # MODA at t holds for every threshold in (next lower score, t]: a 'pre' step on ascending t
        ax_m.step(c.threshold[::-1], m["MODA"][::-1], where="pre", color=color, label=name)
        ax_pr.plot(m["recall"], m["precision"], color=color, label=name)
        for t, marker, face, what in ((_per_method(protocol_t, name), "o", color, "protocol"),
                                      (_per_method(oracle_t, name), "D", "none", "oracle")):
            if t is None or c.threshold.size == 0:
                continue
            p = c.at(t)
            ax_m.plot([t], [p["MODA"]], marker, color=color, mfc=face, ms=8,
                      label=f"{name}: {what} t = {t:.3g} (MODA {p['MODA']:.1f})")
            ax_pr.plot([p["recall"]], [p["precision"]], marker, color=color, mfc=face, ms=8)
    ax_m.set_xlabel("score threshold t (predictions with score >= t kept)")
    ax_m.set_ylabel("MODA (%)")
    ax_m.set_title("MODA against threshold (strict matching)")
    lo = [np.nanmin(c.metrics()["MODA"][np.isfinite(c.metrics()["MODA"])], initial=0.0) for c in curves.values()]
    ax_m.set_ylim(max(min(lo), -100.0) - 2, 102)
    ax_m.legend(fontsize=7, loc="lower left")
    ax_pr.set_xlabel("recall (%)")
    ax_pr.set_ylabel("precision (%)")
    ax_pr.set_title("precision-recall over thresholds")
    ax_pr.set_xlim(0, 101)
    ax_pr.set_ylim(0, 101)
    ax_pr.grid(alpha=0.3)
    ax_m.grid(alpha=0.3)
    fig.tight_layout()
    return write_bytes(path, figure_png(fig, dpi=110), force=force)
