"""`mvbench synth OUT --layout gmvd`: a GMVD-like collection (DATASETS/scene*/config*/seq*/ with a
config.json each, train_datapath.csv / test_datapath.csv) that mvbench loads as a collection,
every sequence on its own grid, seeded and byte-identical, written whole or not at all."""
from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("cv2")

from gmvdsets import cli  # noqa: E402
from mvbench.datasets import load_dataset  # noqa: E402
from mvbench.datasets.collection import load_collection  # noqa: E402
from mvbench.datasets.config import read_config  # noqa: E402
from mvbench.errors import OutputExistsError, UsageError  # noqa: E402
from mvbench.synth import collection as synth_collection  # noqa: E402
from mvbench.synth.scene import MARKER, synth  # noqa: E402

#: the collection most tests read: 3 scenes, 3 frames, 6 people inside and 2 outside (about 3 s)
ARGS = dict(layout="gmvd", scenes=3, frames=3, people=6, outside=2, scale=0.05, seed=0)
#: the smallest collection (determinism, --force): 2 scenes, 1 frame (about 1 s)
SMALL = dict(layout="gmvd", scenes=2, frames=1, people=3, outside=0, scale=0.04)
SEQ = re.compile(r"DATASETS/scene(\d+)/config(\d+)/seq(\d+)$")
CONFIG_KEYS = ["Dataset", "num_cam", "num_frames", "img_shape", "grid_shape", "grid_cell", "origin", "region_size"]


@pytest.fixture(scope="module")
def coll(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("gmvd") / "coll"
    r = synth(root, **ARGS)
    assert r.root == root and r.n_images == sum(len(s.cams) * 3 for s in r.sequences)
    return root


def sequences(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.glob("DATASETS/scene*/config*/seq*"))


def files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


# ---- structure ------------------------------------------------------------------------------
def test_the_collection_has_scenes_configs_and_sequences_in_gmvds_folders(coll):
    assert sorted(p.name for p in coll.iterdir()) == ["DATASETS", MARKER, "test_datapath.csv", "train_datapath.csv"]
    names = sequences(coll)
    tree: dict[int, dict[int, list[int]]] = {}
    for n in names:
        k, c, s = map(int, SEQ.fullmatch(n).groups())
        tree.setdefault(k, {}).setdefault(c, []).append(s)
    assert sorted(tree) == [1, 2, 3]
    for k, cfgs in tree.items():
        assert sorted(cfgs) in ([1], [1, 2]), k
        assert all(sorted(s) in ([1], [1, 2]) for s in cfgs.values()), k
    assert any(len(cfgs) == 2 for cfgs in tree.values())                       # a scene with two configs
    assert any(len(s) == 2 for cfgs in tree.values() for s in cfgs.values())   # a config with two sequences
    for n in names:
        seq = coll / n
        for sub in ("annotations_positions", "calibrations/intrinsic", "calibrations/extrinsic", "Image_subsets",
                    "truth"):
            assert (seq / sub).is_dir(), (n, sub)
        assert (seq / "config.json").is_file() and (seq / MARKER).is_file()
        assert sorted(p.name for p in (seq / "annotations_positions").iterdir()) == ["00000.json", "00001.json",
                                                                                    "00002.json"]


def test_every_scene_has_its_own_rig_grid_and_origin(coll):
    by_scene: dict[str, list] = {}
    for n in sequences(coll):
        by_scene.setdefault(n.rsplit("/", 2)[0], []).append(load_dataset(coll / n))
    cams = {s: len(dss[0].cameras) for s, dss in by_scene.items()}
    assert all(3 <= len(ds.cameras) <= 8 for dss in by_scene.values() for ds in dss)
    assert len(set(cams.values())) == len(cams)                 # the scenes' first configs: distinct counts
    grids = {s: dss[0].grid for s, dss in by_scene.items()}
    assert all(ds.grid == grids[s] for s, dss in by_scene.items() for ds in dss)   # configs share the ground
    assert len({g.shape for g in grids.values()}) == len(grids)
    assert grids["DATASETS/scene1"].origin == (0.0, 0.0)
    assert any(g.origin != (0.0, 0.0) for g in grids.values())
    for s, dss in by_scene.items():                              # a scene's configs place cameras differently
        configs = {ds.root.parent.name: tuple(map(tuple, np.round([c.center for c in ds.cameras], 3))) for ds in dss}
        assert len(set(configs.values())) == len(configs), s


# ---- config.json ----------------------------------------------------------------------------
def test_every_config_json_matches_its_sequence_folder(coll):
    import cv2
    for n in sequences(coll):
        seq = coll / n
        cfg = json.loads((seq / "config.json").read_text())
        assert list(cfg) == CONFIG_KEYS, n
        n_cams = len(list((seq / "calibrations" / "extrinsic").glob("extr_Camera*.xml")))
        assert cfg["num_cam"] == n_cams == len(list((seq / "Image_subsets").iterdir())), n
        img = cv2.imread(str(seq / "Image_subsets" / "C1" / "0000.jpg"))
        assert cfg["img_shape"] == list(img.shape[:2]) == [54, 96], n
        frames = [int(p.stem) for p in (seq / "annotations_positions").glob("*.json")]
        assert cfg["num_frames"] == max(frames) + 1 == len(frames) == 3, n
        R, C = cfg["grid_shape"]
        pids = [r["positionID"] for p in (seq / "annotations_positions").glob("*.json")
                for r in json.loads(p.read_text())]
        assert pids and max(pids) < R * C, n
        assert cfg["region_size"] == pytest.approx([R * cfg["grid_cell"], C * cfg["grid_cell"]]), n
        rc = read_config(seq, "multiviewx")
        assert rc.unit == "m" and "only in metres" in rc.unit_rule and "region_size" in rc.unit_rule
        marker_grid = json.loads((seq / MARKER).read_text())["grid"]
        assert rc.grid.shape == (C, R) and list(rc.grid.shape) == marker_grid["shape"]     # x = pos % C
        assert list(rc.grid.origin) == cfg["origin"] == marker_grid["origin"] and rc.grid.cell == marker_grid["cell"]


def test_each_sequence_loads_with_its_own_grid_and_its_annotations_are_the_truth(coll):
    for n in sequences(coll):
        ds = load_dataset(coll / n)
        assert ds.config is not None and ds.grid == ds.config.grid and ds.kind.startswith("multiviewx")
        gt = ds.ground_truth("all").sort_values(["frame", "id"]).reset_index(drop=True)
        truth = pd.read_csv(coll / n / "truth" / "tracks.csv")
        truth = truth[truth["inside"] == 1].sort_values(["frame", "id"]).reset_index(drop=True)
        assert len(gt) == len(truth) > 0, n
        assert (gt["frame"].to_numpy() == truth["frame"].to_numpy()).all()
        assert (gt["id"].to_numpy() == truth["id"].to_numpy()).all()
        err = np.hypot(gt["x"] - truth["x"], gt["y"] - truth["y"])
        assert err.max() < ds.grid.cell, n
        assert ds.grid.contains(truth[["x", "y"]].to_numpy()).all()


# ---- split files ----------------------------------------------------------------------------
def test_the_split_files_hold_the_last_scene_out_for_test(coll):
    rows = {s: list(csv.reader((coll / f"{s}_datapath.csv").read_text().splitlines())) for s in ("train", "test")}
    names = sequences(coll)
    listed = {r[1].removeprefix("./GMVD_DATA/"): r for rs in rows.values() for r in rs}
    assert sorted(listed) == names and len(listed) == sum(len(rs) for rs in rows.values())
    for split, rs in rows.items():
        for split_name, path, ratio, sample in rs:
            assert split_name == split and path.startswith("./GMVD_DATA/DATASETS/scene")
            assert ratio == ("1" if split == "train" else "0") and sample == "3"
    assert {r[1].split("/")[3] for r in rows["test"]} == {"scene3"}
    assert "scene3" not in {r[1].split("/")[3] for r in rows["train"]}
    c = load_collection(coll)
    assert [s.name for s in c.sequences] == [r[1].removeprefix("./GMVD_DATA/") for r in rows["train"] + rows["test"]]
    test = c.split_frames("test")
    assert test and all(n.startswith("DATASETS/scene3/") and f == [0, 1, 2] for n, f in test.items())
    train = c.split_frames("train")
    assert len(train) == len(rows["train"]) and all(f == [0, 1, 2] for f in train.values())
    gt = c.ground_truth("test")
    assert set(gt["sequence"]) == set(test) and len(gt) == sum(len(load_dataset(coll / n).ground_truth("all"))
                                                               for n in test)


def test_mvbench_info_lists_the_scenes_configs_sequences_cameras_and_frames(coll):
    code, out, err = cli("info", coll)
    assert code == 0, err
    n_seq, n_cfg = len(sequences(coll)), len({n.rsplit("/", 1)[0] for n in sequences(coll)})
    assert f"scenes      3; configs {n_cfg}; sequences {n_seq}" in out.splitlines()
    for n in sequences(coll):
        row = next(ln for ln in out.splitlines() if ln.strip().startswith(n + " "))
        cams = len(load_dataset(coll / n).cameras)
        test = n.startswith("DATASETS/scene3/")
        assert f"cameras {cams}" in row and "num_frames 3" in row
        assert ("train 0  test 3" if test else "train 3  test 0") in row, row
    code, out, err = cli("info", coll, "--json")
    s = json.loads(out)
    n_test = sum(1 for n in sequences(coll) if n.startswith("DATASETS/scene3/"))
    assert s["frames"] == {"train": 3 * (n_seq - n_test), "test": 3 * n_test}
    assert [sc["name"] for sc in s["scenes"]] == ["DATASETS/scene1", "DATASETS/scene2", "DATASETS/scene3"]


def test_an_eval_of_the_ground_truth_on_a_sequence_scores_moda_100(coll, tmp_path):
    seq = coll / next(n for n in sequences(coll) if n.startswith("DATASETS/scene3/"))
    gt = load_dataset(seq).ground_truth("all")
    pred = tmp_path / "pred.csv"
    gt[["frame", "x", "y"]].to_csv(pred, index=False)
    code, out, err = cli("eval", pred, "--root", seq, "--split", "all", "--bootstrap", "0", "--json", "-", "-q")
    assert code == 0, err
    m = json.loads(out)["methods"][0]["metrics"]
    assert m["MODA"] == 100.0 and m["recall"] == 100.0 and m["precision"] == 100.0
    gt.iloc[1:][["frame", "x", "y"]].to_csv(pred, index=False)       # one person missed: not 100
    code, out, err = cli("eval", pred, "--root", seq, "--split", "all", "--bootstrap", "0", "--json", "-", "-q")
    assert code == 0, err
    assert json.loads(out)["methods"][0]["metrics"]["MODA"] < 100.0


# ---- determinism ----------------------------------------------------------------------------
def test_the_same_seed_gives_identical_bytes_and_another_seed_another_collection(tmp_path):
    a = synth(tmp_path / "a", seed=5, **SMALL)
    synth(tmp_path / "b", seed=5, **SMALL)
    synth(tmp_path / "c", seed=6, **SMALL)
    fa, fb, fc = files(tmp_path / "a"), files(tmp_path / "b"), files(tmp_path / "c")
    assert fa == fb and len(fa) > 20
    assert fa != fc
    differs = [k for k in fa.keys() & fc.keys() if k.endswith("config.json") and fa[k] != fc[k]]
    assert differs or fa.keys() != fc.keys()
    marker = json.loads(fa[MARKER])
    assert marker["layout"] == "gmvd" and marker["args"]["seed"] == 5 and marker["args"]["scenes"] == 2
    assert {sc["name"] for sc in marker["scenes"]} == {"DATASETS/scene1", "DATASETS/scene2"}
    assert marker["test_scene"] == "DATASETS/scene2" and len(a.sequences) == len(sequences(tmp_path / "a"))


# ---- atomic output, --force -----------------------------------------------------------------
def test_the_collection_appears_only_when_complete(tmp_path, monkeypatch):
    out, seen = tmp_path / "coll", []
    real = synth_collection.write_set

    def spy(root, *a, **k):
        seen.append((out.exists(), any(p.name.endswith(".tmp") for p in tmp_path.iterdir())))
        return real(root, *a, **k)
    monkeypatch.setattr(synth_collection, "write_set", spy)
    synth(out, **SMALL)
    assert seen and all(s == (False, True) for s in seen)
    assert out.is_dir() and sorted(p.name for p in tmp_path.iterdir()) == ["coll"]

    def boom(root, *a, **k):
        if "scene2" in str(root):
            raise RuntimeError("disk full")
        return real(root, *a, **k)
    monkeypatch.setattr(synth_collection, "write_set", boom)
    with pytest.raises(RuntimeError):
        synth(tmp_path / "other", **SMALL)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["coll"]


def test_force_replaces_only_a_synthetic_set(tmp_path):
    out = tmp_path / "coll"
    synth(out, seed=1, **SMALL)
    before = files(out)
    with pytest.raises(OutputExistsError, match="--force"):
        synth(out, seed=2, **SMALL)
    assert files(out) == before
    synth(out, seed=2, force=True, **SMALL)
    assert json.loads((out / MARKER).read_text())["args"]["seed"] == 2 and files(out) != before
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputExistsError, match="notes.txt"):
        synth(out, seed=3, force=True, **SMALL)
    assert (out / "notes.txt").read_text() == "mine"
    (out / "notes.txt").unlink()
    # a single set and a collection replace each other with --force, and each keeps its own layout
    synth(out, rig="ring:3", frames=1, people=2, outside=0, scale=0.04, force=True)
    assert (out / "annotations_positions").is_dir() and not (out / "DATASETS").exists()
    assert "layout" not in json.loads((out / MARKER).read_text())["args"]
    synth(out, force=True, **SMALL)
    assert (out / "DATASETS").is_dir() and not (out / "annotations_positions").exists()
    user = tmp_path / "user"
    (user / "DATASETS").mkdir(parents=True)
    (user / "train_datapath.csv").write_text("train,./DATASETS/x,1,1\n")
    with pytest.raises(OutputExistsError, match="did not make it"):
        synth(user, force=True, **SMALL)
    assert sorted(p.name for p in user.iterdir()) == ["DATASETS", "train_datapath.csv"]
    assert not list(tmp_path.glob(".*.tmp"))


# ---- options --------------------------------------------------------------------------------
BAD_CLI = [
    (["--layout", "gmvd", "--rig", "ring:4"], "--rig ring:4 does not apply to --layout gmvd"),
    (["--layout", "gmvd", "--rig", "wildtrack"], "--rig wildtrack does not apply to --layout gmvd"),
    (["--layout", "gmvd", "--density", "uniform"], "--density uniform does not apply to --layout gmvd"),
    (["--layout", "gmvd", "--scenes", "1"], "--scenes must be an integer in 2..20, got 1"),
    (["--layout", "gmvd", "--scenes", "21"], "--scenes must be an integer in 2..20, got 21"),
    (["--scenes", "3"], "--scenes applies only to --layout gmvd"),
    (["--layout", "gmvd", "--frames", "0"], "--frames must be an integer"),
    (["--layout", "gmvd", "--people", "100000"], "at most"),
]


@pytest.mark.parametrize("extra,message", BAD_CLI, ids=[" ".join(e) for e, _ in BAD_CLI])
def test_options_that_make_no_sense_are_one_line_and_exit_2(tmp_path, extra, message):
    code, out, err = cli("synth", tmp_path / "x", "--scale", "0.04", "--frames", "1", "-q", *extra)
    assert code == 2 and message in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []


def test_a_bad_layout_and_python_only_tracks_are_refused(tmp_path):
    code, _, err = cli("synth", tmp_path / "x", "--layout", "wildtrack")
    assert code == 2 and "--layout" in err
    with pytest.raises(UsageError, match="--layout must be dataset or gmvd"):
        synth(tmp_path / "x", layout="GMVD")
    with pytest.raises(UsageError, match="tracks= does not apply"):
        synth(tmp_path / "x", tracks=object(), **SMALL)
    assert list(tmp_path.iterdir()) == []
