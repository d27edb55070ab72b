"""annotate-outside's acceptance figures (precision and recall at 0.3 m, docs/outside.md) on a
set written by `mvbench synth` (truth = its outside files)."""
import numpy as np
import pytest

from mvbench.datasets import load_dataset
from mvbench.views.detections2d import detections_from_annotations
from mvbench.outside.annotate import annotate_outside
from mvbench.synth.scene import synth

from test_outside_synth import score


@pytest.fixture(scope="module")
def synth_set(tmp_path_factory):
    pytest.importorskip("cv2")
    root = tmp_path_factory.mktemp("synth_outside") / "mvx"
    synth(root, rig="multiviewx", frames=3, people=15, outside=30, scale=1.0, seed=1)
    ds = load_dataset(root)
    truth = {f: {"outside": np.array([o.xy for o in ds.outside(f)]).reshape(-1, 2)} for f in ds.frames}
    assert sum(len(t["outside"]) for t in truth.values()) == 90
    return ds, truth


def test_true_boxes_of_everyone_recover_outside_people(synth_set):
    ds, truth = synth_set
    s = score(annotate_outside(ds, detections_from_annotations(ds, outside=True, seed=1)), truth, 0.3)
    assert s["precision"] >= 0.95 and s["recall"] >= 0.95, s


def test_noisy_boxes_recover_most_outside_people(synth_set):
    ds, truth = synth_set
    dets = detections_from_annotations(ds, outside=True, seed=1, jitter=1.0, miss=0.1, false=0.05)
    s = score(annotate_outside(ds, dets), truth, 0.3)
    assert s["precision"] >= 0.8 and s["recall"] >= 0.8, s
