"""End to end: `mvbench baseline train` / `predict` on a few real Wildtrack frames (tiny config)."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("torch")

from clirun import run  # noqa: E402




@pytest.fixture(scope="module")
def trained(tmp_path_factory, wildtrack_root):
    out = tmp_path_factory.mktemp("bl") / "run"
    rc = run(["baseline", "train", str(wildtrack_root), "--out", str(out), "--config", "tiny", "--epochs", "1",
              "--no-appearance", "--standing-point", "bottom", "--max-frames", "4", "--quiet", "--threads", "1"])
    assert rc == 0
    return out


def test_train_writes_checkpoints_log_and_config(trained):
    for name in ("model.pt", "last.pt", "log.jsonl", "config.json"):
        assert (trained / name).is_file(), name
    log = [json.loads(line) for line in (trained / "log.jsonl").read_text().splitlines()]
    assert len(log) == 1 and log[0]["epoch"] == 1
    assert set(log[0]["val"]) >= {"MODA", "MODP", "precision", "recall", "threshold"}
    cfg = json.loads((trained / "config.json").read_text())
    assert cfg["config"]["appearance"] is False and cfg["config"]["standing"] == "bottom"
    # validation frames come from the train split's tail, never the test split
    assert cfg["val_frames"][1] <= 1795


def test_train_refuses_a_used_folder_and_resumes(trained, wildtrack_root, capsys):
    rc = run(["baseline", "train", str(wildtrack_root), "--out", str(trained), "--config", "tiny", "--epochs", "1",
              "--no-appearance", "--quiet"])
    assert rc == 2 and "--resume" in capsys.readouterr().err
    rc = run(["baseline", "train", str(wildtrack_root), "--out", str(trained), "--epochs", "2", "--resume",
              "--quiet", "--threads", "1"])
    assert rc == 0
    log = [json.loads(line) for line in (trained / "log.jsonl").read_text().splitlines()]
    assert [r["epoch"] for r in log] == [1, 2]


def test_predict_writes_a_file_that_mvbench_eval_reads(trained, wildtrack_root, tmp_path):
    from mvbench.baseline.predict import predict
    from mvbench.evaluation.files.readers import read_detections
    out = tmp_path / "pred.csv"
    df = predict(wildtrack_root, trained / "model.pt", frames=[1800, 1805], out=out, threshold=0.0)
    back = read_detections(out)
    assert len(back) == len(df) > 0
    assert set(back["frame"]) <= {1800, 1805}
    x0, x1, y0, y1 = -3.0, 9.0, -9.0, 27.0
    assert back["x"].between(x0, x1).all() and back["y"].between(y0, y1).all()
    again = predict(wildtrack_root, trained / "model.pt", frames=[1800, 1805], threshold=0.0)
    np.testing.assert_allclose(again[["x", "y"]].to_numpy(), df[["x", "y"]].to_numpy())  # deterministic
    rc = run(["baseline", "predict", str(wildtrack_root), "--ckpt", str(trained / "model.pt"), "--out", str(out)])
    assert rc == 2  # exists, no --force


def test_predict_rejects_impossible_ablations(trained, wildtrack_root, tmp_path):
    from mvbench.baseline.predict import Predictor
    from mvbench.errors import UsageError
    with pytest.raises(UsageError):
        Predictor.from_checkpoint(trained / "model.pt", standing="learned")  # trained without a regressor
    rc = run(["baseline", "predict", str(wildtrack_root), "--ckpt", str(tmp_path / "none.pt"),
              "--out", str(tmp_path / "p.csv")])
    assert rc == 2


def test_predict_from_a_detections_file(trained, wildtrack_root, tmp_path):
    from mvbench.baseline.predict import predict
    from mvbench.datasets import load_dataset
    from mvbench.views.detections2d import detections_from_annotations, write_detections2d
    ds = load_dataset(wildtrack_root)
    dets = tmp_path / "dets.csv"
    write_detections2d(dets, detections_from_annotations(ds, frames=[1800, 1805]))
    a = predict(wildtrack_root, trained / "model.pt", frames=[1800, 1805], threshold=0.0, boxes=str(dets))
    b = predict(wildtrack_root, trained / "model.pt", frames=[1800, 1805], threshold=0.0, boxes="oracle",
                noise={"jitter": 0.0, "miss": 0.0, "false": 0.0})
    assert len(a) > 0
    # the same boxes from a file or from the noiseless oracle give the same detections
    np.testing.assert_allclose(a[["x", "y"]].to_numpy(), b[["x", "y"]].to_numpy(), atol=1e-6)
    empty = tmp_path / "none.csv"
    write_detections2d(empty, detections_from_annotations(ds, frames=[1800]).iloc[:0])
    c = predict(wildtrack_root, trained / "model.pt", frames=[1800], threshold=0.0, boxes=str(empty))
    # no boxes, no points: the heatmap is the network's empty-scene output, below the boxes' peaks
    assert set(c["frame"]) <= {1800} and c["score"].max() <= a["score"].max()


def test_predict_all_scores_writes_every_peak_above_the_floor_with_its_score(trained, wildtrack_root, tmp_path):
    from mvbench.baseline.decode import ALL_SCORES_FLOOR
    from mvbench.baseline.predict import predict
    from mvbench.evaluation.files.readers import read_detections
    frames = [1800, 1805]
    usual = predict(wildtrack_root, trained / "model.pt", frames=frames)
    every = predict(wildtrack_root, trained / "model.pt", frames=frames, all_scores=True, out=tmp_path / "all.txt")
    floor = predict(wildtrack_root, trained / "model.pt", frames=frames, threshold=ALL_SCORES_FLOOR)
    assert every.attrs["all_scores"] and every.attrs["threshold"] == ALL_SCORES_FLOOR
    np.testing.assert_array_equal(every[["x", "y", "score"]].to_numpy(), floor[["x", "y", "score"]].to_numpy())
    assert len(every) >= len(usual) and every["score"].min() >= ALL_SCORES_FLOOR
    back = read_detections(tmp_path / "all.txt", "mvdet", score_column=4)       # 'frame gx gy score'
    assert back["score"].tolist() == every["score"].tolist()
