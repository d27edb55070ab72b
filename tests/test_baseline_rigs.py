"""The baseline on rigs of one's own: `mvbench baseline train` / `predict` on a config.json sequence
(its grid, origin and cameras) and on a GMVD collection whose sequences have different grids and
camera counts (one rig-agnostic model; predictions per sequence in its own metres)."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("torch")

from conftest import need_data  # noqa: E402
from gmvdsets import RIG_TEST, RIG_TRAIN, SMALL_RIG, cli, custom_rig, rig_collection  # noqa: E402

QUICK = ("--config", "tiny", "--epochs", "1", "--no-appearance", "--max-frames", "4", "--quiet", "--threads", "1")


@pytest.fixture(scope="module")
def coll(tmp_path_factory):
    return rig_collection(tmp_path_factory.mktemp("rigs"))


@pytest.fixture(scope="module")
def coll_run(coll):
    out = coll.parent / "run"
    code, _, err = cli("baseline", "train", coll, "--out", out, *QUICK)      # learned standing points (tiny's)
    assert code == 0, err
    return out


def _area(grid_shape, origin, cell=0.025):
    """(x0, x1, y0, y1) metres of a GMVD-order grid_shape [R, C] (x counts C cells)."""
    return origin[0], origin[0] + grid_shape[1] * cell, origin[1], origin[1] + grid_shape[0] * cell


def test_a_custom_rig_trains_and_predicts_inside_its_own_area(tmp_path):
    rig = custom_rig(tmp_path, cameras=[0, 2, 4])
    run = tmp_path / "run"
    code, _, err = cli("baseline", "train", rig, "--out", run, *QUICK, "--standing-point", "bottom")
    assert code == 0, err
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["kind"] == "multiviewx" and "sequences" not in cfg
    import torch
    ckpt = torch.load(run / "model.pt", weights_only=False)
    assert ckpt["grid"]["shape"] == [1200, 800] and ckpt["grid"]["origin"] == [-2.0, -3.0] and ckpt["n_views"] == 3
    assert ckpt["pillar_grid"]["shape"] == [150, 100]                     # 0.2 m pillars over 30 x 20 m
    code, _, err = cli("baseline", "predict", rig, "--ckpt", run / "model.pt", "--split", "all", "--all-scores",
                       "--out", tmp_path / "p.csv")
    assert code == 0, err
    p = pd.read_csv(tmp_path / "p.csv")
    x0, x1, y0, y1 = -2.0, 28.0, -3.0, 17.0
    assert len(p) > 0 and p["x"].between(x0, x1).all() and p["y"].between(y0, y1).all()
    assert (p["x"] < 0).any() and (p["y"] < 0).any()                       # where MultiviewX's own grid has no cell
    # a one-folder model predicts on another rig too (new-scene generalization), saying what differs
    code, _, err = cli("baseline", "predict", need_data("multiviewx"), "--ckpt", run / "model.pt", "--split", "all",
                       "--all-scores", "--out", tmp_path / "q.csv")
    assert code == 0, err
    assert "another rig than training's" in err and "differs from the checkpoint's" in err
    q = pd.read_csv(tmp_path / "q.csv")
    assert len(q) > 0 and q["x"].between(0, 25).all() and q["y"].between(0, 16).all()   # MultiviewX's own area


def test_a_collection_trains_one_model_on_every_train_sequence(coll, coll_run):
    cfg = json.loads((coll_run / "config.json").read_text())
    assert cfg["collection"] == str(coll) and cfg["kind"] is None
    seqs = {q["name"]: q for q in cfg["sequences"]}
    assert list(seqs) == list(RIG_TRAIN)
    assert [len(seqs[n]["cameras"]) for n in RIG_TRAIN] == [6, 3]
    assert seqs[RIG_TRAIN[0]]["grid"]["shape"] == [1200, 800] and seqs[RIG_TRAIN[1]]["grid"]["shape"] == [1120, 720]
    assert sum(q["fit_frames"][2] for q in seqs.values()) == 4 and all(q["val_frames"][2] >= 1 for q in seqs.values())
    import torch
    ckpt = torch.load(coll_run / "model.pt", weights_only=False)
    assert ckpt["grid"] is None and ckpt["n_views"] is None and ckpt["pillar_grid"] is None
    assert [q["name"] for q in ckpt["sequences"]] == list(RIG_TRAIN)
    assert ckpt["standing"]["n_views"] == 0                               # no view identity: any rig
    log = [json.loads(line) for line in (coll_run / "log.jsonl").read_text().splitlines()]
    assert len(log) == 1 and log[0]["val"]["N_gt"] > 0                    # validated on both sequences' frames


def test_predicting_a_collection_writes_one_csv_with_a_sequence_column(coll, coll_run, tmp_path):
    out = tmp_path / "pred.csv"
    code, _, err = cli("baseline", "predict", coll, "--ckpt", coll_run / "model.pt", "--split", "test",
                       "--all-scores", "--out", out)
    assert code == 0, err
    p = pd.read_csv(out)
    assert list(p.columns) == ["sequence", "frame", "x", "y", "score"]
    assert set(p["sequence"]) == {RIG_TEST} and sorted(set(p["frame"])) == list(range(0, 2000, 200))
    # Wildtrack's rig (7 cameras, 12 x 36 m from (-3, -9)): each sequence in its own metres
    assert p["x"].between(-3, 9).all() and p["y"].between(-9, 27).all() and (p["y"] > 16).any()
    code, _, err = cli("baseline", "predict", coll, "--ckpt", coll_run / "model.pt", "--split", "train",
                       "--out", tmp_path / "train.csv", "--all-scores")
    assert code == 0 and "were used for training" in err, err
    t = pd.read_csv(tmp_path / "train.csv")
    assert list(dict.fromkeys(t["sequence"])) == list(RIG_TRAIN)
    x0, x1, y0, y1 = _area(SMALL_RIG["grid_shape"], SMALL_RIG["origin"])
    small = t[t["sequence"] == RIG_TRAIN[1]]
    assert small["x"].between(x0, x1).all() and small["y"].between(y0, y1).all() and (small["x"] < 0).any()


def test_a_collections_model_predicts_one_sequence_folder_of_any_rig(coll, coll_run, tmp_path):
    out = tmp_path / "seq.csv"
    code, _, err = cli("baseline", "predict", coll / RIG_TEST, "--ckpt", coll_run / "model.pt", "--split", "test",
                       "--out", out, "--threshold", "0.05")
    assert code == 0, err
    p = pd.read_csv(out)
    assert list(p.columns) == ["frame", "x", "y", "score"] and set(p["frame"]) <= set(range(1800, 2000, 5))
    assert p["x"].between(-3, 9).all() and p["y"].between(-9, 27).all()
    # ... and the plain MultiviewX test data (6 cameras, its own grid), in the field's grid text
    code, _, err = cli("baseline", "predict", need_data("multiviewx"), "--ckpt", coll_run / "model.pt",
                       "--out", tmp_path / "mvx.txt", "--all-scores")
    assert code == 0, err
    cells = np.loadtxt(tmp_path / "mvx.txt", ndmin=2)
    assert len(cells) and cells[:, 1].max() < 1000 and cells[:, 2].max() < 640


def test_resuming_a_collection_run_keeps_its_sequences_and_frames(coll, coll_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(coll_run, run)
    code, _, err = cli("baseline", "train", coll, "--out", run, "--epochs", "2", "--resume", "--quiet", "--threads", "1")
    assert code == 0, err
    assert [json.loads(x)["epoch"] for x in (run / "log.jsonl").read_text().splitlines()] == [1, 2]
    code, _, err = cli("baseline", "train", coll / RIG_TRAIN[0], "--out", run, "--epochs", "3", "--resume", "--quiet")
    assert code == 2 and err.count("\n") == 1 and "trained on a collection" in err




def test_coverage_on_a_collection_is_refused_before_anything_is_written(coll, tmp_path):
    out = tmp_path / "run"
    code, _, err = cli("baseline", "train", coll, "--out", out, *QUICK, "--coverage")
    assert code == 2 and err.count("\n") == 1 and "--coverage is a static input of one rig" in err and str(coll) in err
    assert not out.exists()


def test_a_grid_the_pillars_do_not_tile_is_refused_naming_the_sequence(tmp_path):
    root = rig_collection(tmp_path)
    seq = root / RIG_TRAIN[1]
    cfg = json.loads((seq / "config.json").read_text())
    (seq / "config.json").write_text(json.dumps(dict(cfg, grid_shape=[700, 1100])))   # 27.5 x 17.5 m
    out = tmp_path / "run"
    code, _, err = cli("baseline", "train", root, "--out", out, *QUICK)
    assert code == 2 and err.count("\n") == 1 and str(seq) in err and "does not tile the 27.5 x 17.5 m area" in err
    assert not out.exists()


def test_a_collections_predictions_are_csv_only_and_frames_are_one_folders(coll, coll_run, tmp_path):
    from mvbench.baseline.predict import baseline_predict
    from mvbench.errors import UsageError
    for name in ("p.txt", "p.json"):
        code, _, err = cli("baseline", "predict", coll, "--ckpt", coll_run / "model.pt", "--out", tmp_path / name)
        assert code == 2 and err.count("\n") == 1 and "one CSV with a sequence column" in err
        assert not (tmp_path / name).exists()
    with pytest.raises(UsageError, match="frames= names frames of one dataset folder"):
        baseline_predict(coll, coll_run / "model.pt", frames=[1])


def test_a_collection_without_train_frames_is_refused(tmp_path):
    root = rig_collection(tmp_path)
    (root / "train_datapath.csv").unlink()
    code, _, err = cli("baseline", "train", root, "--out", tmp_path / "run", *QUICK)
    assert code == 2 and err.count("\n") == 1 and "names no train frames" in err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("extra,ok,needle", [(["--standing-point", "learned"], True, "box bottoms"),
                                             (["--standing-point", "bottom", "--coverage"], False, "--coverage")])
def test_a_one_folder_model_on_another_rig_replaces_or_refuses_what_knows_its_cameras(tmp_path, extra, ok, needle):
    rig = custom_rig(tmp_path, cameras=[0, 2, 4], dst_name="rig3b")
    run = tmp_path / "run"
    code, _, err = cli("baseline", "train", rig, "--out", run, *[a for a in QUICK if a not in ("--standing-point", "bottom")],
                       *extra)
    assert code == 0, err
    code, _, err = cli("baseline", "predict", need_data("multiviewx"), "--ckpt", run / "model.pt", "--out",
                       tmp_path / "q.csv")
    assert (code == 0) is ok and needle in err, err
    assert (tmp_path / "q.csv").exists() is ok


def test_cameras_on_a_collection_by_names_in_every_sequence(tmp_path):
    from gmvdsets import RIG_TRAIN, rig_collection
    root = rig_collection(tmp_path)
    run = tmp_path / "run"
    code, _, err = cli("baseline", "train", root, "--out", run, *QUICK, "--standing-point", "bottom", "--cameras", "1,2")
    assert code == 2 and "different rigs" in err and not run.exists()
    code, _, err = cli("baseline", "train", root, "--out", run, *QUICK, "--standing-point", "bottom",
                       "--cameras", "Camera1,Camera2")
    assert code == 2 and f"sequence {RIG_TRAIN[1]}" in err and "Camera2" in err and not run.exists()
    code, _, err = cli("baseline", "train", root, "--out", run, *QUICK, "--standing-point", "bottom",
                       "--cameras", "Camera3,Camera1")
    assert code == 0, err
    cfg = json.loads((run / "config.json").read_text())
    assert [q["cameras"] for q in cfg["sequences"]] == [["Camera3", "Camera1"]] * 2
    # predicting the two train sequences with those cameras (names present in both)
    code, _, err = cli("baseline", "predict", root, "--ckpt", run / "model.pt", "--split", "train", "--cameras", "Camera1",
                       "--out", tmp_path / "p.csv")
    assert code == 0, err
    assert set(pd.read_csv(tmp_path / "p.csv")["sequence"]) <= set(RIG_TRAIN)
