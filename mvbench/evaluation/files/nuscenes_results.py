"""nuScenes detection result JSON (EarlyBird's ``mAP_pred.json`` / ``mAP_gt.json``) as a raw table.

``{"meta": {...}, "results": {sample_token: [{"translation": [x, y, z], "detection_score": s, ...}]}}``;
each sample token must be a frame number (EarlyBird writes ``str(frame)``). Rows come sample by
sample in the file's order, boxes in their order: the list the devkit builds. The unit of x, y
is the layout's (the presets ``nuscenes``: metres, ``nuscenes-cm``: centimetres).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mvbench.errors import FormatError

_HINT = 'expected {"results": {"<frame>": [{"translation": [x, y, z], "detection_score": s}, ...]}}'


def _number(v, p: Path, where: str, what: str) -> float:
    if type(v) not in (int, float) or not math.isfinite(v):
        raise FormatError(f"{what} must be a finite number, found {str(v)[:40]}", p, where, hint=_HINT)
    return float(v)


def read_nuscenes(p: Path):
    """Columns frame, x, y and score (when every box has ``detection_score``) of a result file."""
    from mvbench.evaluation.files.readers import RawTable
    from mvbench.fileio import read_json

    doc = read_json(p, "nuScenes result file", label="invalid JSON")
    results = doc.get("results") if isinstance(doc, dict) else None
    if not isinstance(results, dict):
        raise FormatError("not a nuScenes result file (no 'results' object)", p, hint=_HINT)
    frame, xs, ys, score = [], [], [], []
    for token, boxes in results.items():
        if not (token.isascii() and token.isdigit()):
            raise FormatError(f"sample token {token[:40]!r} is not a frame number", p, f"results.{token[:40]}",
                              hint="mvbench reads result files whose sample tokens are frame numbers (EarlyBird's)")
        if not isinstance(boxes, list):
            raise FormatError("each sample must hold a list of boxes", p, f"results.{token}", hint=_HINT)
        for i, box in enumerate(boxes):
            where = f"results.{token}[{i}]"
            t = box.get("translation") if isinstance(box, dict) else None
            if not isinstance(t, list) or len(t) < 2:
                raise FormatError("box without a translation [x, y, z]", p, where, hint=_HINT)
            frame.append(int(token))
            xs.append(_number(t[0], p, where, "translation x"))
            ys.append(_number(t[1], p, where, "translation y"))
            if "detection_score" in box:
                score.append(_number(box["detection_score"], p, where, "detection_score"))
    if score and len(score) != len(frame):
        raise FormatError(f"{len(frame) - len(score)} box(es) without detection_score", p, hint=_HINT)
    f = np.asarray(frame, np.float64)
    return RawTable(str(p), f, np.asarray(xs, np.float64), np.asarray(ys, np.float64),
                    np.asarray(score, np.float64) if score else None, single_line=f.size == 1)
