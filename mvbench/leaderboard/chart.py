"""The leaderboard's bar chart: one panel per board, one bar per entry, CIs as error bars.

PNG bytes depend on the matplotlib/FreeType build, so the chart carries the data hash in a PNG
text chunk (``mvbench-data-sha256``); freshness checks compare that, not the pixels.
"""
from __future__ import annotations

import io
import struct
import zlib

from mvbench.leaderboard.boards import BoardSet, Entry
from mvbench.leaderboard.rows import uses_ground_truth
from mvbench.leaderboard.render import by_board, data_hash, metric_title

HASH_KEY = "mvbench-data-sha256"
COLOURS = {"quoted": "#8aa6dc", "computed": "#f0a640"}


def render_chart(boards: BoardSet, entries: list[Entry], metric: str, selected: list[str]) -> bytes:
    """PNG bytes of the chart (matplotlib, Agg backend, imported here only)."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    groups = [(bid, [e for e in es if e.value(metric) is not None])
              for bid, es in by_board(boards, entries, selected, metric).items()]
    groups = [(bid, es) for bid, es in groups if es]
    heights = [max(1.2, 0.32 * len(es) + 0.8) for _, es in groups] or [1.0]
    fig = Figure(figsize=(8.5, sum(heights) + 0.9), dpi=110)
    if not groups:
        ax = fig.add_subplot(1, 1, 1)
        ax.text(0.5, 0.5, "no entries", ha="center", va="center")
        ax.set_axis_off()
    else:
        axes = fig.subplots(len(groups), 1, squeeze=False, gridspec_kw={"height_ratios": heights})[:, 0]
        lows = [min([e.value(metric) for _, es in groups for e in es]
                    + [e.ci[metric][0] for _, es in groups for e in es if metric in e.ci])]
        xmin = max(0.0, min(90.0, 10 * int(lows[0] // 10) - 10)) if lows[0] >= 0 else 10 * int(lows[0] // 10)
        for ax, (bid, es) in zip(axes, groups):
            es = es[::-1]  # best at the top
            ys = range(len(es))
            vals = [e.value(metric) for e in es]
            ax.barh(list(ys), [v - xmin for v in vals], left=xmin, height=0.7,
                    color=[COLOURS[e.provenance] for e in es], edgecolor="none")
            for y, e in zip(ys, es):
                ci = e.ci.get(metric)
                if ci:  # a CI that does not hold its value (a forged run) still draws: whiskers >= 0
                    v = e.value(metric)
                    ax.errorbar([v], [y], xerr=[[max(0.0, v - ci[0])], [max(0.0, ci[1] - v)]],
                                fmt="none", ecolor="#333333", elinewidth=1.2, capsize=3)
                ax.text(min(e.value(metric), 100) + 0.4 if not ci else min(ci[1], 100) + 0.4, y,
                        f"{e.value(metric):.1f}", va="center", fontsize=7.5)
            labels = [e.method + ("" if e.provenance == "quoted" else f" [{e.mode}]")
                      + (" [GT inputs]" if uses_ground_truth(e.inputs) else "")
                      for e in es]
            ax.set_yticks(list(ys))
            ax.set_yticklabels(labels, fontsize=8)
            ax.set_xlim(xmin, 104)
            ax.set_title(boards.get(bid).title, fontsize=10, loc="left")
            ax.grid(axis="x", color="#dddddd", linewidth=0.6)
            ax.set_axisbelow(True)
            for side in ("top", "right"):
                ax.spines[side].set_visible(False)
        axes[-1].set_xlabel(f"{metric_title(metric)} (%)")
        fig.legend(handles=[Patch(color=COLOURS["quoted"], label="quoted (MvCHM paper, Table 1)"),
                            Patch(color=COLOURS["computed"], label="computed by mvbench (bars: CI)")],
                   loc="upper right", fontsize=8, frameon=False, ncol=2)
    fig.suptitle(f"{metric_title(metric)} by board", x=0.02, ha="left", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None,
                                             HASH_KEY: data_hash(boards, entries, metric, selected)})
    return buf.getvalue()


def png_text(data: bytes) -> dict[str, str]:
    """The tEXt chunks of a PNG as a dict (zTXt/iTXt included)."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return {}
    out, pos = {}, 8
    while pos + 8 <= len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"tEXt" and b"\0" in body:
            k, v = body.split(b"\0", 1)
            out[k.decode("latin-1")] = v.decode("latin-1")
        elif kind == b"zTXt" and b"\0" in body:
            k, v = body.split(b"\0", 1)
            out[k.decode("latin-1")] = zlib.decompress(v[1:]).decode("latin-1")
        elif kind == b"iTXt" and b"\0" in body:
            k, rest = body.split(b"\0", 1)
            comp, _method, rest = rest[0], rest[1], rest[2:]
            _lang, _, rest = rest.partition(b"\0")
            _tkey, _, text = rest.partition(b"\0")
            out[k.decode("latin-1")] = (zlib.decompress(text) if comp else text).decode("utf-8")
        if kind == b"IEND":
            break
        pos += 12 + n
    return out


#: pictures are "the same" when their sizes are equal and at most this share of pixels differs by
#: more than :data:`PIXEL_TOL` in a channel (text antialiasing of another FreeType build stays below)
DIFFERENT_SHARE = 0.02
PIXEL_TOL = 0.25


def same_picture(a: bytes, b: bytes) -> bool:
    """Do two PNGs show the same picture (same size, nearly every pixel alike)?"""
    import io

    import numpy as np
    from matplotlib.image import imread

    try:
        x, y = imread(io.BytesIO(a), format="png"), imread(io.BytesIO(b), format="png")
    except (ValueError, OSError, SyntaxError):
        return False
    if x.shape != y.shape:
        return False
    far = (np.abs(x.astype(float) - y.astype(float)) > PIXEL_TOL).any(axis=-1) if x.ndim == 3 else (
        np.abs(x.astype(float) - y.astype(float)) > PIXEL_TOL)
    return float(far.mean()) <= DIFFERENT_SHARE
