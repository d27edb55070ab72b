"""Outside proposals scored against true outside positions, matched as `mvbench eval` matches."""
from __future__ import annotations

import numpy as np

from mvbench.outside.model import FrameResult


def score_proposals(results: list[FrameResult], truth: dict, radius: float = 0.3) -> dict:
    """Outside proposals vs true outside positions ``truth[frame]`` ((n, 2) metres), matched as
    ``mvbench eval`` matches (within ``radius`` m, most matches, then least distance). Returns
    precision, recall, tp, proposed, true, median_error_m (of the matches), inside_unannotated."""
    from mvbench.evaluation.matching.strict import match_strict
    pf, pxy, tf, txy = [], [], [], []
    for r in results:
        pred = np.array([q.xy for q in r.outside]).reshape(-1, 2)
        true = np.asarray(truth.get(r.frame, np.zeros((0, 2))), dtype=np.float64).reshape(-1, 2)
        pf.append(np.full(len(pred), r.frame, np.int64))
        tf.append(np.full(len(true), r.frame, np.int64))
        pxy.append(pred)
        txy.append(true)
    cat = lambda parts, shape: np.concatenate(parts) if parts else np.zeros(shape)  # noqa: E731
    m = match_strict(cat(tf, (0,)).astype(np.int64), cat(txy, (0, 2)), cat(pf, (0,)).astype(np.int64),
                     cat(pxy, (0, 2)), radius)
    n_pred, n_true, tp = sum(map(len, pf)), sum(map(len, tf)), len(m)
    return {"precision": tp / max(n_pred, 1), "recall": tp / max(n_true, 1), "tp": tp, "proposed": n_pred,
            "true": n_true, "median_error_m": float(np.median(m.dist)) if tp else float("nan"),
            "inside_unannotated": sum(len(r.inside) for r in results)}
