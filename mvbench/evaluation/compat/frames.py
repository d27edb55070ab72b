"""Prediction frames that have no GT at all, in the ``pyeval`` / ``matlab`` modes.

The references score every frame of the prediction file against the whole ``gt.txt`` and accept
frames it does not contain (read in hou-yz/MVDet ``pyeval/evaluateDetection.py`` +
``CLEAR_MOD_HUN.py`` and ``motchallenge-devkit/evaluateDetection.m`` + ``utils/CLEAR_MOD_HUN.m``):

- pyeval numbers the predicted frames 0, 1, ... and loops ``F = max(gt frame number) + 1``
  times, so a predicted frame without GT before the last predicted frame that has GT is a frame
  of false positives, and one after it is never looked at (its predictions are dropped);
- the devkit loops ``F = max(det frame number)`` times: every predicted frame counts, one
  without GT as false positives.

The compat modes do the same (:mod:`mvbench.evaluation.compat.reference`); this module only words the
warning that names those frames and what the reference did with them.
"""
from __future__ import annotations

import numpy as np

from mvbench.evaluation.scoring import shown_list


def frames_without_gt_warning(pred_frames, gt_frames, compat: str, split_frames=None) -> str | None:
    """The warning for predicted frames absent from the GT (None when there are none).

    ``pred_frames`` / ``gt_frames``: the frame column of each table; ``split_frames`` (optional)
    only words a hint when the numbers look like another frame convention.
    """
    pf = np.unique(np.asarray(pred_frames, np.int64))
    gf = np.unique(np.asarray(gt_frames, np.int64))
    pr = np.asarray(pred_frames, np.int64)
    bad = pf[~np.isin(pf, gf)]
    if bad.size == 0:
        return None
    n_rows = lambda fr: int(np.isin(pr, fr).sum())          # noqa: E731
    msg = f"{bad.size} prediction frame(s) have no GT at all: {shown_list(bad)}"
    if compat == "pyeval":
        with_gt = pf[np.isin(pf, gf)]
        last = int(with_gt.max()) if with_gt.size else None
        counted = bad if last is None else bad[bad < last]
        dropped = bad if last is None else bad[bad > last]
        if last is None:
            msg += "; no predicted frame has GT (the original pyeval crashes)"
        else:
            parts = []
            if counted.size:
                parts.append(f"counts the {n_rows(counted)} prediction(s) of {shown_list(counted)} as false positives "
                             f"(before {last}, the last predicted frame with GT)")
            if dropped.size:
                parts.append(f"drops the {n_rows(dropped)} prediction(s) of {shown_list(dropped)} "
                             f"(after {last}, the last predicted frame with GT)")
            msg += "; MVDet's pyeval " + " and ".join(parts) + ", and so does --compat pyeval"
    else:
        msg += (f"; MVDet's MATLAB devkit counts their {n_rows(bad)} prediction(s) as false positives, "
                "and so does --compat matlab")
    hint = _convention_hint(bad, split_frames)
    return msg + (f" ({hint})" if hint else "")


def _convention_hint(bad: np.ndarray, split_frames) -> str | None:
    sf = np.asarray(split_frames if split_frames is not None else [], np.int64)
    if sf.size == 0:
        return None
    if bad.min() >= 0 and bad.max() < sf.size:
        return "if the frames are 0-based indices into the split, pass --frames split-index"
    if np.isin(bad + sf.min(), sf).all():
        return "if the frames are offsets from the split's first frame, pass --frames split-offset"
    return None
