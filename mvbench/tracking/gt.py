"""Ground-truth tracks: the annotations' ``personID`` is a track id (Wildtrack, MultiviewX, their
"+" variants and mvbench's synthetic sets alike). This module measures each id's steps between
its consecutive annotated frames and finds the jumps no pedestrian can make.

Wildtrack has such jumps (see docs/tracking.md): an id that teleports tens of metres and walks on
from there (the id was reused for another person) and single-frame outliers (one annotation far
off, the track continuing where it was). Scored as-is, a tracker that follows both people
correctly would be charged an identity switch. mvbench therefore evaluates tracking against
:func:`split_jumps`'s GT: at a jump the id is split (the rows after it get a new id); a
single-frame outlier becomes its own one-row id. Every change is reported (frame, id, distance).
"""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError
from mvbench.evaluation.files.frameset import distinct
from mvbench.tracking.tracks import as_tracks

#: Faster than this (m/s) between two annotated positions of one id is not a pedestrian (3 m in
#: 0.5 s). Wildtrack has 2.0-2.4 m steps (4-5 m/s), several on the same frames 45 -> 50 (likely
#: annotation timing, not id errors); 6 m/s leaves them alone (docs/tracking.md).
MAX_SPEED = 6.0


def steps(gt, fps: float):
    """One row per pair of consecutive appearances of an id: id, frame_from, frame_to, dt (s),
    distance (m), speed (m/s)."""
    import pandas as pd

    t = as_tracks(gt)
    t = t.sort_values(["id", "frame"], kind="stable")
    i, f = t["id"].to_numpy(), t["frame"].to_numpy()
    x, y = t["x"].to_numpy(), t["y"].to_numpy()
    same = np.flatnonzero(i[1:] == i[:-1])
    dt = (f[same + 1] - f[same]) / float(fps)
    d = np.hypot(x[same + 1] - x[same], y[same + 1] - y[same])
    return pd.DataFrame({"id": i[same + 1], "frame_from": f[same], "frame_to": f[same + 1],
                         "dt": dt, "distance": d, "speed": d / dt})


def step_summary(gt, fps: float) -> dict:
    """Ids, rows, median / max step (m) and the number of jumps, for a dataset's GT table."""
    s = steps(gt, fps)
    return {"ids": int(distinct(np.asarray(gt["id"])).size), "rows": int(len(gt)),
            "median_step_m": float(np.median(s["distance"])) if len(s) else float("nan"),
            "max_step_m": float(s["distance"].max()) if len(s) else float("nan"),
            "jumps": int((s["speed"] > MAX_SPEED).sum())}


def split_jumps(gt, fps: float, max_speed: float = MAX_SPEED):
    """(GT with every jump split into a new id, report of the changes).

    A jump is a step faster than ``max_speed``. A row reached by a jump and left by a jump,
    whose neighbours are within reach of each other, is an outlier: it alone gets a new id.
    Otherwise the rows from the jump on get a new id. New ids count up from the largest id + 1
    in (id, frame) order, so the result is deterministic. The report has one row per change:
    id, frame_from, frame_to, distance (m), speed (m/s), kind ('outlier' | 'split'), new_id.
    """
    import pandas as pd

    if not (np.isfinite(max_speed) and max_speed > 0):
        raise UsageError(f"max_speed must be a positive speed in m/s, not {max_speed!r}")
    t = as_tracks(gt).sort_values(["id", "frame"], kind="stable").reset_index(drop=True)
    i, f = t["id"].to_numpy().copy(), t["frame"].to_numpy()
    xy = t[["x", "y"]].to_numpy()
    n = len(t)
    fast = np.zeros(n + 1, bool)                 # fast[k]: the step into row k is a jump
    if n > 1:
        same = np.flatnonzero(i[1:] == i[:-1])
        sp = np.hypot(*(xy[same + 1] - xy[same]).T) / ((f[same + 1] - f[same]) / float(fps))
        fast[same[sp > max_speed] + 1] = True
    next_id = int(i.max()) + 1 if n else 0
    report, new = [], i.copy()
    k = 1
    while k < n:
        if not fast[k]:
            k += 1
            continue
        d = float(np.hypot(*(xy[k] - xy[k - 1])))
        s = d / ((f[k] - f[k - 1]) / float(fps))
        outlier = fast[k + 1] and _reachable(xy, f, k - 1, k + 1, fps, max_speed)
        if outlier:
            new[k] = next_id
            report.append((int(i[k]), int(f[k - 1]), int(f[k]), d, s, "outlier", next_id))
            fast[k + 1] = False                   # the way back is not a second jump
        else:
            end = k + int(np.argmax(i[k:] != i[k])) if (i[k:] != i[k]).any() else n
            new[k:end] = next_id
            report.append((int(i[k]), int(f[k - 1]), int(f[k]), d, s, "split", next_id))
        next_id += 1
        k += 1
    out = t.assign(id=new)
    rep = pd.DataFrame(report, columns=["id", "frame_from", "frame_to", "distance", "speed", "kind", "new_id"])
    return as_tracks(out), rep


def _reachable(xy, f, a: int, b: int, fps: float, max_speed: float) -> bool:
    dt = (f[b] - f[a]) / float(fps)
    return bool(np.hypot(*(xy[b] - xy[a])) <= max_speed * dt)


def gt_tracks_sha256(gt) -> str:
    """sha256 of a track table as canonical JSON rows [frame, id, x, y] (frame, id order)."""
    import hashlib
    import json

    rows = [[int(f), int(i), float(x), float(y)] for f, i, x, y in
            zip(gt["frame"].tolist(), gt["id"].tolist(), gt["x"].tolist(), gt["y"].tolist())]
    return hashlib.sha256(json.dumps(rows, separators=(",", ":")).encode("utf-8")).hexdigest()
