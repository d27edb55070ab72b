"""Which cameras a baseline run sees: a run on a camera subset of one folder (``--cameras``) and
predicting with other cameras of that rig than training's.

A run on one folder records ``cameras`` (names, 1-based numbers in the folder, the rig's camera
count); a run before camera subsets recorded only ``n_views`` (every camera). The BEV network
pools the cardboards of every view into pillars without view identity, so it runs on any subset
of the rig's cameras. What knows the training cameras' identities: the learned standing-point
regressor of a one-folder run (a one-hot of the view among the training cameras: a view of the
training cameras keeps its slot, another camera has none) and ``--coverage`` (a static map of the
training cameras). Predicting with other cameras than training's is refused only where one of the
two would be wrong, and otherwise says what differs.
"""
from __future__ import annotations

import numpy as np

from mvbench.errors import UsageError


def trained_cameras(ckpt: dict) -> tuple[list[int], int] | None:
    """(0-based camera indices of the folder, the rig's camera count) a one-folder run trained
    with; None for a collection's (rig-agnostic) checkpoint."""
    if ckpt.get("sequences") is not None:
        return None
    rec = ckpt.get("cameras")
    if isinstance(rec, dict) and isinstance(rec.get("numbers"), list) and len(rec["numbers"]) == int(ckpt["n_views"]):
        return [int(n) - 1 for n in rec["numbers"]], int(rec.get("of", ckpt["n_views"]))
    return list(range(int(ckpt["n_views"]))), int(ckpt["n_views"])


def train_source(source, cameras, state=None):
    """The source a run trains on: ``source`` (a Dataset or a Collection) seen by ``cameras`` (a
    list spec; None: every camera, or a resumed run's own subset, from ``state``)."""
    from mvbench.datasets.collection import Collection
    if isinstance(source, Collection):
        names = list(source.split_frames("train"))
        if state is not None:                   # a resumed run keeps each sequence's cameras
            rec = {q.get("name"): q.get("cameras") for q in state.get("sequences") or [] if isinstance(q, dict)}
            for n in names:
                want = rec.get(n)
                if not (isinstance(want, list) and want):
                    continue
                if cameras is not None:
                    sequences_with_cameras(source, [n], cameras)
                if [c.name for c in source.sequence(n).dataset.cameras] != want:
                    if cameras is not None:
                        raise UsageError(f"--cameras {cameras}: the run trained sequence {n} with cameras "
                                         f"{','.join(want)}", hint="a resumed run keeps its cameras; drop --cameras")
                    sequences_with_cameras(source, [n], ",".join(want))
            return source
        if cameras is not None:
            sequences_with_cameras(source, names, cameras)
        return source
    t = trained_cameras(state) if state is not None else None
    if cameras is None:            # the run's own subset (another rig is refused by the resume's rig check)
        return source.with_cameras(tuple(t[0])) if t and t[1] == source.n_views and t[0] != list(range(t[1])) else source
    sub = source.with_cameras(cameras)
    if t is not None and list(sub.view_ids) != t[0]:
        raise UsageError(f"--cameras {cameras}: the run trains with cameras {','.join(str(i + 1) for i in t[0])}",
                         hint="a resumed run keeps its cameras; drop --cameras")
    return sub


def sequences_with_cameras(c, names: list[str], cameras) -> list:
    """The Datasets of a collection's sequences ``names``, each seen by ``cameras`` (set on the
    sequences, so every later use sees them): as numbers only where the sequences share one rig
    (elsewhere the numbers would name other cameras), as names present in each sequence (the
    error names the sequence that lacks one)."""
    from mvbench.datasets.collection import check_camera_list, sequence_error
    from mvbench.errors import MvbenchError

    check_camera_list(c, names, cameras)
    out = []
    for n in names:
        s = c.sequence(n)
        try:
            s.dataset = s.dataset.with_cameras(cameras)      # the cached Dataset, replaced by its subset
        except MvbenchError as e:
            raise sequence_error(e, n, s.root) from None
        out.append(s.dataset)
    return out


def default_cameras(ckpt: dict, ds):
    """``ds`` as a prediction without ``--cameras`` sees it: the training cameras of a run on a
    subset of this rig (the whole folder otherwise)."""
    t = trained_cameras(ckpt)
    if t is None or t[0] == list(range(ds.n_views)) or t[1] != ds.n_views:
        return ds
    return ds.with_cameras(tuple(t[0]))


def camera_plan(ckpt: dict, cfg: dict, ds):
    """(slots or None, warning or None) for predicting on ``ds`` (a folder or a camera subset of
    it): ``slots`` maps each view of ``ds`` to its index among the training cameras (for a
    view-identity regressor); a UsageError where the prediction cameras cannot be served."""
    t = trained_cameras(ckpt)
    if t is None:
        return None, None
    train, _ = t
    used = list(ds.view_ids) if ds.view_ids is not None else list(range(ds.n_views))
    if used == train:
        return None, None
    names = ds.rig_names
    have = ",".join(str(i + 1) for i in train)
    want = ",".join(str(i + 1) for i in used)
    if cfg.get("coverage"):
        raise UsageError(f"--cameras {want}: the model was trained with cameras {have} and --coverage, a static map "
                         "of those cameras", ds.root, hint="predict with the training cameras, or train without --coverage")
    slots = None
    reg = ckpt.get("standing") or {}
    if cfg.get("standing") == "learned" and int(reg.get("n_views", 0) or 0) > 0:
        unknown = [names[i] for i in used if i not in train]
        if unknown:
            raise UsageError(f"--cameras {want}: the model's learned standing-point regressor knows the training "
                             f"cameras {have} by identity, not {', '.join(unknown)}", ds.root,
                             hint="predict with --standing-point bottom (or oracle), or with training cameras only")
        slots = [train.index(i) for i in used]
    extra = [i for i in used if i not in train]
    note = (f"the model was trained with cameras {have} of {len(names)}; predicting with {want}"
            + (" (fewer views: fewer cardboards per person than in training)" if len(used) < len(train) else "")
            + (f" (cameras {', '.join(names[i] for i in extra)} unseen in training)" if extra else "")
            + "; the threshold was chosen on validation with the training cameras")
    return slots, note


class SlotRegressor:
    """A view-identity regressor of the training cameras used on a subset of them: each view of
    the subset keeps its training slot in the one-hot."""

    def __init__(self, regressor, slots: list[int], n_train: int):
        self.regressor, self.slots, self.n_train = regressor, np.asarray(slots, np.int64), int(n_train)

    def predict(self, boxes, views, cameras):
        full = [None] * self.n_train
        for v, s in enumerate(self.slots):
            full[int(s)] = cameras[v]
        return self.regressor.predict(boxes, self.slots[np.asarray(views, np.int64)], full)
