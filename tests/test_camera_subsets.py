"""--cameras LIST on info, mask, synth, the torch adapter and the baseline: what each records and
that only those views are used; the one-line refusals."""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from conftest import need_data  # noqa: E402
from gmvdsets import cli, rig_collection  # noqa: E402


def _raw_view_counts(root: Path, cams: list[int]) -> np.ndarray:
    """Per annotated person (with a box somewhere), how many of ``cams`` (0-based) have a box,
    read straight from the JSON files."""
    out = []
    for p in sorted((root / "annotations_positions").glob("*.json")):
        for rec in json.loads(p.read_text()):
            boxed = {v["viewNum"] for v in rec["views"] if v["xmax"] != -1}
            if boxed:
                out.append(len(boxed & set(cams)))
    return np.array(out)


# ---- the dataset seen by a subset ---------------------------------------------------------
def test_with_cameras_keeps_the_rigs_ground_truth(wildtrack):
    sub = wildtrack.with_cameras("5,1,3")
    assert [c.name for c in sub.cameras] == ["IDIAP1", "CVLab1", "CVLab3"]
    assert sub.view_ids == (4, 0, 2) and sub.n_views == 3
    f = wildtrack.frames[0]
    assert np.array_equal(sub.annotations(f).boxes, wildtrack.annotations(f).boxes[:, [4, 0, 2]], equal_nan=True)
    # the field's convention: the GT does not shrink with the cameras
    assert sub.ground_truth("test").equals(wildtrack.ground_truth("test"))
    assert np.array_equal(sub.view_counts("test"), wildtrack.view_counts("test", [4, 0, 2]))
    assert sub.camera_record == {"names": ["IDIAP1", "CVLab1", "CVLab3"], "numbers": [5, 1, 3], "of": 7,
                                 "rig": [c.name for c in wildtrack.cameras]}
    # a subset of a subset names the folder's cameras
    assert sub.with_cameras("2").view_ids == (0,)


# ---- mvbench info ----------------------------------------------------------------------------
def test_info_cameras_counts_what_the_subset_sees(wildtrack_root):
    code, out, err = cli("info", wildtrack_root, "--cameras", "1,3,5,7", "--json")
    assert code == 0, err
    u = json.loads(out)["subset"]
    assert u["cameras"] == ["CVLab1", "CVLab3", "IDIAP1", "IDIAP3"] and u["numbers"] == [1, 3, 5, 7]
    raw = _raw_view_counts(wildtrack_root, [0, 2, 4, 6])
    assert u["people"]["total"] == len(raw)
    assert u["people"]["by_count"] == np.bincount(raw, minlength=5).tolist()
    assert u["people"]["seen_by_2"] == round(float((raw >= 2).mean()), 4)
    assert u["people"]["mean_cameras"] == round(float(raw.mean()), 3)
    one = json.loads(cli("info", wildtrack_root, "--cameras", "IDIAP2", "--json")[1])["subset"]
    every = json.loads(cli("info", wildtrack_root, "--cameras", "1,2,3,4,5,6,7", "--json")[1])["subset"]
    assert one["area"]["seen_by_2"] == 0.0 and 0 < one["area"]["seen_by_1"] < every["area"]["seen_by_1"] + 1e-9
    assert every["people"]["seen_by_1"] == 1.0              # everyone annotated has a box somewhere
    code, out, _ = cli("info", wildtrack_root, "--cameras", "2,4")
    assert code == 0 and "subset    cameras 2, 4 (CVLab2, CVLab4) of 7" in out


@pytest.mark.parametrize("spec,msg", [("8", "camera 8 is out of range: the dataset has 7 cameras"),
                                      ("0", "camera 0 is out of range"),
                                      ("1,3,1", "camera 1 is given twice"),
                                      ("", "an empty camera"), ("1,,2", "an empty camera"),
                                      ("CVLab9", "no camera named 'CVLab9'")])
def test_bad_camera_lists_are_one_line_errors(wildtrack_root, spec, msg):
    code, out, err = cli("info", wildtrack_root, "--cameras", spec)
    assert code == 2 and msg in err and len(err.strip().splitlines()) == 1 and out == ""


# ---- mvbench mask ----------------------------------------------------------------------------
def test_mask_coverage_of_a_subset(wildtrack_root, tmp_path):
    from mvbench.masks.maskfile import load_mask
    code, _, err = cli("mask", wildtrack_root, "--method", "coverage", "--cameras", "1,3", "--min-views", "2",
                       "--out", tmp_path / "sub.mask.json", "--no-preview")
    assert code == 0, err
    code, _, err = cli("mask", wildtrack_root, "--method", "coverage", "--min-views", "2",
                       "--out", tmp_path / "all.mask.json", "--no-preview")
    assert code == 0, err
    sub, full = load_mask(tmp_path / "sub.mask.json"), load_mask(tmp_path / "all.mask.json")
    cov = sub.meta["parameters"]["coverage"]
    assert cov["cameras"] == ["CVLab1", "CVLab3"] and cov["camera_numbers"] == [1, 3] and cov["of_cameras"] == 7
    assert "cameras" not in full.meta["parameters"]["coverage"]
    # seen by both of cameras 1 and 3: inside the area two of seven see, and smaller
    assert not (sub.array & ~full.array).any() and sub.array.sum() < full.array.sum()
    code, _, err = cli("mask", wildtrack_root, "--method", "coverage", "--cameras", "1,3", "--min-views", "3",
                       "--dry-run")
    assert code == 2 and "--min-views must be 1..2" in err


def test_mask_cameras_needs_coverage(wildtrack_root):
    code, _, err = cli("mask", wildtrack_root, "--method", "margin", "--cameras", "1", "--dry-run")
    assert code == 2 and "--cameras chooses the cameras of --method coverage" in err
    code, _, err = cli("mask", wildtrack_root, "--method", "coverage", "--cameras", "1,1", "--dry-run")
    assert code == 2 and "camera 1 is given twice" in err


# ---- mvbench synth ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def synth_pair(tmp_path_factory):
    pytest.importorskip("cv2")
    d = tmp_path_factory.mktemp("synthcams")
    args = ["--frames", "4", "--people", "5", "--outside", "2", "--scale", "0.1", "-q"]
    assert cli("synth", d / "all", *args)[0] == 0
    code, _, err = cli("synth", d / "sub", *args, "--cameras", "5,1,3")
    assert code == 0, err
    return d / "all", d / "sub"


def test_synth_renders_only_the_listed_cameras(synth_pair):
    from mvbench.datasets import load_dataset
    full_root, sub_root = synth_pair
    full, sub = load_dataset(full_root), load_dataset(sub_root)
    assert [c.name for c in sub.cameras] == ["CVLab1", "CVLab3", "IDIAP1"]     # the rig's order, renumbered
    assert sorted(p.name for p in (sub_root / "Image_subsets").iterdir()) == ["C1", "C2", "C3"]
    marker = json.loads((sub_root / "mvbench_synth.json").read_text())
    assert marker["args"]["cameras"]["numbers"] == [1, 3, 5] and marker["args"]["cameras"]["of"] == 7
    assert [c["name"] for c in marker["rig"]["cameras"]] == ["CVLab1", "CVLab3", "IDIAP1"]
    # the same scene and people, those views only: the images and boxes of the whole rig's set
    for v_sub, v_full in ((0, 0), (1, 2), (2, 4)):
        a = (sub_root / "Image_subsets" / f"C{v_sub + 1}").iterdir()
        for p in a:
            assert p.read_bytes() == (full_root / "Image_subsets" / f"C{v_full + 1}" / p.name).read_bytes()
    # a dataset of those cameras: its ground truth is whom they see (the field's rule on its own files)
    assert len(sub.ground_truth("all")) == int((full.view_counts("all", [0, 2, 4]) > 0).sum())
    for f in full.frames:
        fa, sa = full.annotations(f), sub.annotations(f)
        assert np.array_equal(sa.ids, fa.ids)
        assert np.array_equal(sa.boxes, fa.boxes[:, [0, 2, 4]], equal_nan=True)


def test_synth_cameras_refusals(tmp_path):
    pytest.importorskip("cv2")
    code, _, err = cli("synth", tmp_path / "x", "--frames", "2", "--cameras", "9", "-q")
    assert code == 2 and "camera 9 is out of range: the dataset has 7 cameras" in err
    assert not (tmp_path / "x").exists()
    code, _, err = cli("synth", tmp_path / "y", "--layout", "gmvd", "--cameras", "1", "-q")
    assert code == 2 and "--cameras applies to one rig" in err


# ---- the torch adapter -----------------------------------------------------------------------
def test_torch_adapter_serves_only_those_views(synth_pair):
    pytest.importorskip("torch")
    from mvbench.datasets import load_dataset
    from mvbench.datasets.torch_adapter import torch_dataset
    full = load_dataset(synth_pair[0])
    tds = torch_dataset(full, split="train", cameras="5,2")
    whole = torch_dataset(full, split="train")
    assert tds.cameras == {None: ["IDIAP1", "CVLab2"]}
    it, ref = tds[0], whole[0]
    assert it["images"].shape[0] == 2 and len(it["boxes"]) == 2
    assert np.array_equal(it["images"].numpy(), ref["images"][[4, 1]].numpy())
    assert np.array_equal(it["boxes"][0].numpy(), ref["boxes"][4].numpy())
    assert np.array_equal(it["positions"].numpy(), ref["positions"].numpy())     # GT: the rig's
    with pytest.raises(Exception, match="camera 8 is out of range"):
        torch_dataset(full, cameras="8")


# ---- mvbench baseline train / predict ----------------------------------------------------------
def small_wildtrack(dst: Path, n: int = 30) -> Path:
    """A copy of the Wildtrack test data's calibration and first ``n`` annotation files."""
    src = need_data("wildtrack")
    shutil.copytree(src / "calibrations", dst / "calibrations")
    (dst / "annotations_positions").mkdir(parents=True)
    for p in sorted((src / "annotations_positions").glob("*.json"))[:n]:
        shutil.copy(p, dst / "annotations_positions" / p.name)
    return dst


@pytest.fixture(scope="module")
def subset_run(tmp_path_factory):
    pytest.importorskip("torch")
    d = tmp_path_factory.mktemp("camrun")
    root = small_wildtrack(d / "wt")
    code, _, err = cli("baseline", "train", root, "--out", d / "run", "--config", "tiny", "--epochs", "1",
                       "--max-frames", "3", "--no-appearance", "--threads", "1", "--quiet", "--cameras", "2,4,5,6")
    assert code == 0, err
    return root, d / "run"


def test_baseline_train_records_its_cameras(subset_run):
    from mvbench.baseline.checkpoint import load_checkpoint
    root, run = subset_run
    rec = {"names": ["CVLab2", "CVLab4", "IDIAP1", "IDIAP2"], "numbers": [2, 4, 5, 6], "of": 7}
    cfg = json.loads((run / "config.json").read_text())
    ck = load_checkpoint(run / "model.pt")
    for got in (cfg["cameras"], ck["cameras"]):
        assert {k: got[k] for k in rec} == rec
    assert ck["n_views"] == 4
    assert ck["standing"]["n_views"] == 4           # the regressor's one-hot: the four training cameras


def test_baseline_predict_uses_only_the_listed_views(subset_run, tmp_path):
    from mvbench.baseline.predict import Predictor, baseline_predict
    from mvbench.datasets import load_dataset
    root, run = subset_run
    df = baseline_predict(root, ckpt=run / "model.pt", out=tmp_path / "a.csv", threads=1)
    assert df.attrs["cameras"]["numbers"] == [2, 4, 5, 6] and df.attrs["notes"] == []   # default: training's
    df = baseline_predict(root, ckpt=run / "model.pt", out=tmp_path / "b.csv", threads=1, cameras="2,5")
    assert df.attrs["cameras"]["numbers"] == [2, 5]
    assert len(df.attrs["notes"]) == 1 and "trained with cameras 2,4,5,6 of 7; predicting with 2,5" in df.attrs["notes"][0]
    # the boxes the network is fed come from those views only (noise off: exactly their annotations)
    pred = Predictor.from_checkpoint(run / "model.pt", noise={"jitter": 0.0, "miss": 0.0, "false": 0.0})
    sub = load_dataset(root).with_cameras("2,5")
    f = sub.split("test")[0]
    fb = pred.pipeline(sub).boxes(f, 0)
    ann = sub.annotations(f).boxes
    assert set(fb.views.tolist()) == {0, 1}
    for v, cam in enumerate(sub.cameras):           # each view's boxes: its annotations (clipped to the image)
        w, h = cam.image_size
        want = np.clip(ann[~np.isnan(ann[:, v, 0]), v], 0, [w, h, w, h])
        got = fb.boxes[fb.views == v]
        assert len(got) == len(want)
        assert np.abs(np.sort(got, axis=0) - np.sort(want, axis=0)).max() <= 1.0


def test_baseline_predict_refuses_cameras_the_model_cannot_serve(subset_run, tmp_path):
    root, run = subset_run
    code, _, err = cli("baseline", "predict", root, "--ckpt", run / "model.pt", "--out", tmp_path / "p.csv",
                       "--cameras", "1,3,5,7", "--threads", "1")
    assert code == 2 and "knows the training cameras 2,4,5,6 by identity, not CVLab1, CVLab3, IDIAP3" in err
    assert not (tmp_path / "p.csv").exists()
    # without the view-identity regressor, GMVD's other configuration works, with a warning
    code, _, err = cli("baseline", "predict", root, "--ckpt", run / "model.pt", "--out", tmp_path / "p.csv",
                       "--cameras", "1,3,5,7", "--standing-point", "bottom", "--threads", "1")
    assert code == 0 and "cameras CVLab1, CVLab3, IDIAP3 unseen in training" in err
    for spec, msg in (("8", "camera 8 is out of range"), ("2,2", "camera 2 is given twice")):
        code, _, err = cli("baseline", "predict", root, "--ckpt", run / "model.pt", "--out", tmp_path / "q.csv",
                           "--cameras", spec)
        assert code == 2 and msg in err
    code, _, err = cli("baseline", "train", root, "--out", tmp_path / "r", "--config", "tiny", "--cameras", "0")
    assert code == 2 and "camera 0 is out of range" in err and not (tmp_path / "r").exists()


def test_a_2d_detections_file_keeps_the_rigs_view_numbers(tmp_path):
    from mvbench.baseline.boxes import DetectionsFile
    rows = ["frame,view,xmin,ymin,xmax,ymax,score"] + [f"0,{v},{10 * v},0,{10 * v + 5},20,0.9" for v in range(7)]
    (tmp_path / "d.csv").write_text("\n".join(rows) + "\n")
    fb = DetectionsFile(tmp_path / "d.csv", 7, 0.3, view_ids=(4, 1)).frame(0)
    # view 4 of the rig is view 0 of the subset, view 1 is view 1; the others are not seen
    assert fb.views.tolist() == [1, 0] and fb.boxes[:, 0].tolist() == [10.0, 40.0]


def test_a_resumed_subset_run_keeps_its_cameras(subset_run, tmp_path):
    root, run = subset_run
    shutil.copytree(run, tmp_path / "run")
    code, _, err = cli("baseline", "train", root, "--out", tmp_path / "run", "--resume", "--cameras", "1,2",
                       "--epochs", "2", "--quiet", "--threads", "1")
    assert code == 2 and "the run trains with cameras 2,4,5,6" in err
    code, _, err = cli("baseline", "train", root, "--out", tmp_path / "run", "--resume", "--epochs", "2", "--quiet",
                       "--threads", "1")
    assert code == 0, err
    from mvbench.baseline.checkpoint import load_checkpoint
    ck = load_checkpoint(tmp_path / "run" / "last.pt")
    assert ck["epoch"] == 1 and ck["cameras"]["numbers"] == [2, 4, 5, 6]


def test_outside_people_of_a_subset_are_those_views(mvx_plus):
    sub = mvx_plus.with_cameras("4,2")
    f = mvx_plus.outside_frames[0]
    full, part = mvx_plus.outside(f), sub.outside(f)
    assert len(part) == len(full) > 0
    for a, b in zip(full, part):
        assert b.boxes == (a.boxes[3], a.boxes[1]) and np.allclose(a.xy, b.xy)


def test_a_collection_refuses_camera_numbers_across_rigs_and_info_on_it(tmp_path, subset_run):
    root = rig_collection(tmp_path)
    for args, message in ((["info", root], "different rigs"),
                          (["baseline", "predict", root, "--ckpt", subset_run[1] / "model.pt", "--out", tmp_path / "p.csv"],
                           "knows the training cameras 2,4,5,6 by identity"),       # one test rig: numbers name its cameras
                          (["baseline", "train", root, "--out", tmp_path / "r", "--config", "tiny"], "different rigs")):
        code, _, err = cli(*args, "--cameras", "1")
        assert code == 2 and message in err and err.count("\n") == 1, err
    assert not (tmp_path / "p.csv").exists() and not (tmp_path / "r").exists()
    pytest.importorskip("torch")
    from mvbench.datasets.collection import load_collection
    from mvbench.datasets.torch_adapter import torch_dataset
    with pytest.raises(Exception, match="different rigs"):
        torch_dataset(load_collection(root), split="train", cameras="1")


def test_the_torch_adapter_on_a_collection_takes_camera_names_of_every_sequence(tmp_path):
    """cameras= on a collection as eval --cameras takes it: names present in every sequence of the
    split (each sequence's items then have those views only, in that order); a name one sequence
    lacks is refused naming that sequence."""
    pytest.importorskip("torch")
    from gmvdsets import RIG_TEST, RIG_TRAIN
    from mvbench.datasets.collection import load_collection
    from mvbench.datasets.torch_adapter import torch_dataset
    c = load_collection(rig_collection(tmp_path))
    sub = torch_dataset(c, split="train", images=False, cameras="Camera5,Camera1")
    whole = torch_dataset(c, split="train", images=False)
    assert sub.cameras == {n: ["Camera5", "Camera1"] for n in RIG_TRAIN}
    for i in (0, len(whole) - 1):                                  # an item of each train sequence
        got, ref = sub[i], whole[i]
        assert got["sequence"] == ref["sequence"] and len(got["boxes"]) == 2
        at = [whole.cameras[ref["sequence"]].index(n) for n in ("Camera5", "Camera1")]
        assert all(np.array_equal(got["boxes"][k].numpy(), ref["boxes"][j].numpy()) for k, j in enumerate(at))
        assert np.array_equal(got["positions"].numpy(), ref["positions"].numpy())
    with pytest.raises(Exception, match=f"sequence {RIG_TEST}") as e:
        torch_dataset(c, split="all", images=False, cameras="Camera5,Camera1")
    assert "Camera5" in str(e.value)


def test_info_on_a_collection_of_one_rig_describes_each_sequences_subset(tmp_path):
    from gmvdsets import MULTIVIEWX_CONFIG, copy_set
    root = tmp_path / "one_rig"
    names = ["DATASETS/scene1/config1/seq1", "DATASETS/scene1/config1/seq2"]
    for n in names:
        copy_set(root, "multiviewx", dict(MULTIVIEWX_CONFIG, num_frames=11), n)
    (root / "test_datapath.csv").write_text("".join(f"test,{n},0,0\n" for n in names))
    code, out, err = cli("info", root, "--cameras", "1,3", "--json")
    assert code == 0, err
    seqs = json.loads(out)["sequences"]
    alone = json.loads(cli("info", root / names[0], "--cameras", "1,3", "--json")[1])["subset"]
    assert [q["subset"] for q in seqs] == [alone, alone]
    code, out, _ = cli("info", root, "--cameras", "Camera1,Camera3")
    assert code == 0 and out.count("subset Camera1, Camera3: area seen by >=1") == 2
