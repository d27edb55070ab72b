"""Detection eval's "never a silent 0" checks, applied to track files.

A track file read with the wrong unit, swapped axes or another frame numbering scores a MOTA
near 0 (or far below) without any error. :func:`check_tracks` hands the table, as read, to the
checks of :mod:`mvbench.evaluation.files.checks` (one implementation for both), so the same mistakes
give the same one-line errors; :func:`check_frames` refuses a file whose rows mostly lie in
frames that are not scored, :func:`check_gt_rows` a GT file without rows. Track files have fixed layouts (no ``--axes``/``--unit``/
``--frames``), so the hints say to convert the file, or ``--no-check`` /
``--allow-extra-frames`` to score it as read.
"""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.frameset import distinct

#: The layout of each track format, as detection eval's checks describe a file read.
_METRES = ("csv", "json")


def _as_read(t, path, fmt: str, grid):
    """(RawTable, Layout) of track table ``t`` as its format read it: the numbers in the file
    (metres, or grid cells for the BEV MOT text) and how they became metres."""
    from mvbench.evaluation.files.layouts import Layout
    from mvbench.evaluation.files.readers import RawTable

    xy = np.column_stack([np.asarray(t["x"], np.float64), np.asarray(t["y"], np.float64)])
    frame = np.asarray(t["frame"], np.int64)
    if fmt in _METRES:
        return RawTable(str(path), frame, xy[:, 0], xy[:, 1]), Layout(fmt, kind=fmt, ncols=None, unit="m")
    cells = grid.xy_to_cell(xy, rounding=False) if len(frame) else xy
    return (RawTable(str(path), frame, np.asarray(cells[:, 0], np.float64), np.asarray(cells[:, 1], np.float64)),
            Layout(fmt, kind=fmt, ncols=None, unit="grid"))


def _advice(opts: str) -> str:
    """What to do when the file fits as read with ``opts``: track files have no such options."""
    return (f"track files have no {opts}: rewrite it in a track layout (csv, json: x, y in metres; "
            "earlybird, tracktacular: grid cells), or pass --no-check to score it as read")


def check_tracks(t, path, fmt: str, grid, gt=None, radius: float = 1.0, what: str = "track rows",
                 warn=None) -> None:
    """FormatError when track table ``t`` (read from ``path`` as ``fmt``) looks misread: all
    rows in a tiny box (the wrong unit), most rows outside ``grid``'s area (swapped axes, cm),
    or, given ``gt``, under half of the rows within ``radius`` of a GT point of their frame
    while another axis/unit reading puts most of them, and twice as many, there (a tracker
    follows people: a well-read file has most rows near one). A few rows outside: ``warn``."""
    if grid is None or len(t) == 0:
        return
    from mvbench.evaluation.files.checks import check_area, check_fit, check_spread, gt_hit_fraction

    fmt = "csv" if fmt == "auto" else fmt
    raw, lay = _as_read(t, path, fmt, grid)
    check_spread(t, raw, lay, grid, what, advice=_advice)
    check_area(t, raw, lay, grid, what, warn=warn, advice=_advice)
    if gt is not None and len(gt):
        hit = gt_hit_fraction(gt, t, radius) or 0.0
        check_fit(raw, lay, grid, gt, int(round(hit * len(t))), len(t), radius, what=what, advice=_advice,
                  below=0.5)


def check_gt_rows(g, path) -> None:
    """UsageError for a GT track file without rows: it could only score every prediction as a
    false positive (MOTA -inf)."""
    if len(g) == 0:
        raise UsageError("the GT track file has no rows: every prediction would be a false positive", path,
                         hint="give the GT tracks, or --dataset/--root for the dataset's annotations")


def check_frames(t, frames, path, allow_extra: bool = False) -> int:
    """The number of rows of ``t`` in frames that are not among the scored ``frames``; a
    UsageError when that is most of them (the file would score as all missed), unless
    ``allow_extra``: the hint names the frame numbering the file seems to use."""
    from mvbench.evaluation.files.checks import frame_convention

    f = np.asarray(t["frame"], np.int64)
    outside = ~np.isin(f, np.asarray(frames, np.int64))
    n_out = int(outside.sum())
    if allow_extra or 2 * n_out <= f.size:
        return n_out
    extra = distinct(f[outside])
    shown = ", ".join(map(str, extra[:6].tolist())) + (f", ... ({extra.size} frames)" if extra.size > 6 else "")
    conv = frame_convention(extra, frames)
    hint = (f"they look like {conv}: write the dataset's frame numbers; " if conv else "")
    raise UsageError(f"{n_out} of {f.size} track rows lie in frames that are not scored ({shown})", path,
                     hint=hint + "--allow-extra-frames scores the rows of the scored frames only")
