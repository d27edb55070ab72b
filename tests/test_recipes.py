"""docs/architecture.md's recipes, followed literally: a throwaway metric goes through evaluate,
the report, the JSON and CSV, the bootstrap and the leaderboard (collect, render); a throwaway
dataset kind goes through load, eval and track, and a throwaway layout family's folder with its
own config.json through load, info and eval. If a recipe leaves a step out, these fail."""
from __future__ import annotations

import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
LB = REPO / "leaderboard"


def _f1(c):
    tp, fp, fn = (np.asarray(c[k], np.float64) for k in ("TP", "FP", "FN"))
    with np.errstate(divide="ignore", invalid="ignore"):
        return 100.0 * (2 * tp) / (2 * tp + fp + fn)


@pytest.fixture
def f1():
    """Recipe "Add a metric", step 1: one entry of the metric table (registered, as code outside
    the package would; an entry written into METRIC_TABLE does the same)."""
    from mvbench.evaluation.metrics import Metric, register_metric, unregister_metric

    m = Metric("F1", "detection", _f1, needs=("TP", "FP", "FN"), bounds=(0.0, 100.0),
               undefined="no GT and no predictions")
    register_metric(m)
    yield m
    unregister_metric("F1")


def test_a_new_metric_reaches_every_report_and_the_leaderboard(f1, tmp_path, wildtrack_root, predictions_root):
    from mvbench.evaluation import report
    from mvbench.evaluation.run import evaluate_files
    from mvbench.evaluation.scoring import evaluate
    from mvbench.leaderboard.folder import collect
    from mvbench.leaderboard.publish import rendered

    # evaluate() on empty input: undefined, with a note naming why (no KeyError)
    nothing = {"frame": np.zeros(0, np.int64), "x": np.zeros(0), "y": np.zeros(0)}
    empty = evaluate(nothing, nothing)
    assert np.isnan(empty.metrics["F1"]) and "F1 is undefined here (no GT and no predictions)" in empty.notes

    # a whole evaluation: the terminal table, JSON, CSV and the bootstrap interval carry it
    pred = predictions_root / "mvdet_wildtrack" / "test-demo.txt"
    r = evaluate_files([str(pred)], root=str(wildtrack_root), bootstrap=50)
    m = r.methods[0]
    c = m.result.counts
    assert m.result.metrics["F1"] == pytest.approx(200 * c["TP"] / (2 * c["TP"] + c["FP"] + c["FN"]))
    head = report.table(r).splitlines()[1]
    assert re.search(r"\bF1\b", head) and head.index("recall") < head.index("F1") < head.index("TP")
    doc = r.document()
    assert doc["methods"][0]["metrics"]["F1"] == pytest.approx(m.result.metrics["F1"])
    lo, hi = doc["methods"][0]["ci"]["F1"]
    assert lo <= m.result.metrics["F1"] <= hi
    csv_head = report.csv_text(r).splitlines()[0].split(",")
    assert "F1" in csv_head and "F1_ci_lo" in csv_head

    # the leaderboard: runs written before F1 existed stay valid; F1 comes from their counts
    boards, entries = collect(LB)
    computed = [e for e in entries if e.provenance == "computed"]
    assert computed and all(e.metrics["F1"] is not None for e in computed)
    e = computed[0]
    assert e.metrics["F1"] == pytest.approx(200 * e.counts["TP"] / (2 * e.counts["TP"] + e.counts["FP"] + e.counts["FN"]))
    assert all(e.metrics["F1"] is None for e in entries if e.provenance == "quoted")   # published.csv has no F1

    # render: a column, and the boards ranked by it
    files = rendered(LB, metric="F1", chart=False)
    md = files["README.md"].decode()
    assert "| # | method | MODA | MODP | precision | recall | F1 | provenance |" in md
    assert "best first by **F1**" in md
    assert '<th data-key="F1" data-type="num">F1</th>' in files["index.html"].decode()

    # a fresh result with F1 passes the leaderboard's validation and its re-evaluation
    from mvbench.leaderboard.records import validate_result
    from mvbench.leaderboard.reeval import compare, reevaluate
    out = tmp_path / "r.json"
    out.write_text(json.dumps(doc))
    validate_result(doc, out)
    compare(doc, reevaluate(doc, out, [tmp_path]), out)


def test_without_the_new_metric_the_table_is_unchanged():
    from mvbench.evaluation.metrics import BOARD_METRICS, METRICS, TRACK_METRICS

    assert tuple(METRICS) == tuple(BOARD_METRICS) == ("MODA", "MODP", "precision", "recall")
    assert TRACK_METRICS[:3] == ("MOTA", "MOTP", "MOTP_m") and "F1" not in METRICS


@pytest.fixture
def toy_kind():
    """Recipe "Add a layout family", step 1: one DatasetKind entry (here a Wildtrack-like layout
    whose cameras are Toy1..Toy7, filmed at 5 frames per second)."""
    from mvbench.datasets.kinds import KINDS, register_kind, unregister_kind

    toy = replace(KINDS["wildtrack"], name="toytrack", base="toytrack", camera_pattern=r"Toy\d+$",
                  folder_names=("toytrack",), name_aliases=(), frame_rate=5.0)
    register_kind(toy)
    yield toy
    unregister_kind("toytrack")


def _toy_folder(src: Path, dst: Path) -> Path:
    """The Wildtrack test data with its cameras renamed Toy1..Toy7."""
    shutil.copytree(src / "annotations_positions", dst / "annotations_positions")
    for sub in ("intrinsic_zero", "intrinsic_original", "extrinsic"):
        d = src / "calibrations" / sub
        if not d.is_dir():
            continue
        (dst / "calibrations" / sub).mkdir(parents=True)
        names = sorted(p.name for p in d.glob("*.xml"))
        for i, n in enumerate(names, 1):
            prefix = n.split("_")[0]
            shutil.copy(d / n, dst / "calibrations" / sub / f"{prefix}_Toy{i}.xml")
    return dst


def test_a_new_dataset_kind_loads_scores_and_tracks_at_its_own_frame_rate(toy_kind, tmp_path, wildtrack_root,
                                                                           predictions_root):
    from mvbench.datasets import load_dataset
    from mvbench.evaluation.run import evaluate_files
    from mvbench.tracking.eval_files import evaluate_tracks
    from mvbench.tracking.run import track_file

    root = _toy_folder(wildtrack_root, tmp_path / "toy")
    ds = load_dataset(root)                                   # detected from the camera names
    assert ds.kind == "toytrack" and len(ds.split("test")) == 40
    pred = predictions_root / "mvdet_wildtrack" / "test-demo.txt"
    toy = evaluate_files([str(pred)], root=str(root), bootstrap=0).methods[0].result
    wt = evaluate_files([str(pred)], root=str(wildtrack_root), bootstrap=0).methods[0].result
    assert toy.counts == wt.counts and toy.metrics == wt.metrics
    s = track_file(pred, tmp_path / "t.csv", root=str(root))
    assert s["settings"]["fps"] == 5.0                        # the tracker asks the registry
    # the GT jump split too: at 5 fps a step takes 0.2 s longer than at 10 fps, so fewer steps
    # are faster than the speed limit than on the same rows read as Wildtrack
    toy_t = evaluate_tracks([str(tmp_path / "t.csv")], root=str(root), split="all", allow_extra_frames=True,
                            bootstrap=0)
    wt_t = evaluate_tracks([str(tmp_path / "t.csv")], root=str(wildtrack_root), split="all",
                           allow_extra_frames=True, bootstrap=0)
    assert len(toy_t.gt_changes) < len(wt_t.gt_changes) and toy_t.settings["dataset"] == "toytrack"


@pytest.fixture
def rig_family():
    """Recipe "Add a layout family", step 1: the family's conventions (MultiviewX's files, cameras
    named Cam1, Cam2, ..., 4 frames per second) and no grid of its own: every folder of it carries a
    config.json (``needs_config``), which gives the grid, camera count, image size and frames."""
    from mvbench.datasets.kinds import KINDS, register_kind, unregister_kind

    fam = replace(KINDS["multiviewx"], name="camrig", base="camrig", camera_pattern=r"Cam\d+$",
                  folder_names=("camrig",), name_aliases=(), frame_rate=4.0, needs_config=True)
    register_kind(fam)
    yield fam
    unregister_kind("camrig")


def _rig_folder(tmp_path: Path) -> Path:
    """MultiviewX's test people on a 30 x 20 m grid from (-2, -3) m with 4 of its cameras, renamed Cam1..Cam4."""
    from gmvdsets import custom_rig
    root = custom_rig(tmp_path, cameras=[0, 1, 3, 5], dst_name="camrig_seq")
    for p in sorted((root / "calibrations").glob("*/*.xml")):
        p.rename(p.with_name(p.name.replace("_Camera", "_Cam")))
    names = sorted(p.name for p in (root / "calibrations" / "extrinsic").iterdir())
    assert names == ["extr_Cam1.xml", "extr_Cam2.xml", "extr_Cam4.xml", "extr_Cam6.xml"]
    return root


def test_a_new_layout_family_loads_its_folders_with_their_config_json_and_scores_them(rig_family, tmp_path):
    from gmvdsets import cli
    from mvbench.datasets import load_dataset
    from mvbench.errors import DataError
    from mvbench.evaluation.run import evaluate_files

    root = _rig_folder(tmp_path)
    ds = load_dataset(root)                                   # the family detected from the camera names
    assert ds.kind == "camrig" and ds.n_views == 4 and ds.frame_rate == 4.0
    assert ds.grid.shape == (1200, 800) and ds.grid.origin == (-2.0, -3.0)       # config.json's, not the kind's
    code, out, err = cli("info", root)
    assert code == 0, err
    assert "kind      camrig" in out and "grid      1200 x 800 cells of 2.5 cm from (-2, -3) m" in out
    assert "num_cam 4" in out and "Cam6" in out
    pred = tmp_path / "pred.csv"
    ds.ground_truth("test")[["frame", "x", "y"]].to_csv(pred, index=False)
    res = evaluate_files([str(pred)], root=str(root), bootstrap=0).methods[0].result
    assert res.metrics["MODA"] == 100.0 and res.counts["TP"] == len(ds.ground_truth("test"))
    code, out, err = cli("eval", pred, "--root", root, "--bootstrap", "0", "--json", "-", "-q")
    assert code == 0 and json.loads(out)["methods"][0]["metrics"]["MODA"] == 100.0, err
    (root / "config.json").unlink()                           # a family folder without its config.json
    with pytest.raises(DataError, match="no config.json: a camrig folder's grid, cameras and frames come from"):
        load_dataset(root)
    code, _, err = cli("info", root)
    assert code == 2 and err.count("\n") == 1 and "no config.json" in err
