"""The nuScenes block of scored files (mvbench.evaluation.scored.nuscenes_ap): its rule on hand-made cases,
and equality with nuscenes-devkit itself (run in its own interpreter, $MVBENCH_NUSCENES_PYTHON) on
random, tied, empty and real cases, and on EarlyBird-style result files read with --format nuscenes-cm."""
from __future__ import annotations

import json
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from mvbench.errors import FormatError, UsageError
from mvbench.evaluation.scored import nuscenes_ap as nap
from mvbench.evaluation.scored.nuscenes_ap import KEYS, devkit_distance, fused_distance, nuscenes_ap, plain_distance
from mvbench.evaluation.files.readers import read_detections

TOL = 1e-9

# The oracle: the devkit's own config, box class, accumulate and calc_ap; a case is GT rows
# [frame, x, y] and prediction rows [frame, x, y, score], listed frame by frame as mvbench lists them.
DRIVER = r'''
import json, sys
import numpy as np
from nuscenes.eval.common.config import config_factory
from nuscenes.eval.common.data_classes import EvalBoxes
from nuscenes.eval.common.loaders import load_prediction
from nuscenes.eval.detection.algo import accumulate, calc_ap
from nuscenes.eval.detection.data_classes import DetectionBox

cfg = config_factory("detection_cvpr_2019")

def boxes(rows):
    eb = EvalBoxes()
    for r in rows:
        eb.add_boxes(str(r[0]), [DetectionBox(sample_token=str(r[0]), translation=(r[1], r[2], 0.0),
                                              size=(0.5, 0.5, 1.8), rotation=(1.0, 0.0, 0.0, 0.0),
                                              detection_name="pedestrian",
                                              detection_score=float(r[3]) if len(r) > 3 else -1.0)])
    return eb

def aps(gt, pred):
    out = [100 * calc_ap(accumulate(gt, pred, "pedestrian", cfg.dist_fcn_callable, t), cfg.min_recall,
                         cfg.min_precision) for t in cfg.dist_ths]
    return out + [float(np.mean(out))]

job = json.load(sys.stdin)
if job["mode"] == "points":
    res = [aps(boxes(c["gt"]), boxes(c["pred"])) for c in job["cases"]]
elif job["mode"] == "files":          # EarlyBird's evaluation/mAP_nuscenes.py path: the loader, then the same
    res = [aps(load_prediction(g, cfg.max_boxes_per_sample, DetectionBox)[0],
               load_prediction(p, cfg.max_boxes_per_sample, DetectionBox)[0]) for p, g in job["cases"]]
else:                                 # the devkit's centre distance of 2-vectors
    res = [float(np.linalg.norm(np.array(a) - np.array(b))) for a, b in job["cases"]]
json.dump({"thresholds": cfg.dist_ths, "result": res}, sys.stdout)
'''


def devkit(job: dict, tmp_path: Path) -> dict:
    from oracles import nuscenes_python

    exe = nuscenes_python()
    drv = tmp_path / "nusc_driver.py"
    drv.write_text(DRIVER)
    run = subprocess.run([exe, str(drv)], input=json.dumps(job), capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout)
    assert out["thresholds"] == [0.5, 1.0, 2.0, 4.0]
    return out


def _rows(f, xy, s=None) -> list:
    """Rows frame by frame (ascending), file order inside a frame: the list mvbench's order refers to."""
    o = np.argsort(np.asarray(f), kind="stable")
    return [[int(f[i]), float(xy[i][0]), float(xy[i][1])] + ([float(s[i])] if s is not None else []) for i in o]


def _ours(case) -> list[float]:
    r = nuscenes_ap(*case)
    return [r[k] for k in KEYS]


def _random_cases(n: int, seed: int) -> list[tuple]:
    """Crowded frames on the 2.5 cm grid (distances of exactly 0.5 ... 4 m occur), scores with many ties,
    plus free-floating points; some cases without GT or without predictions."""
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(n):
        nf, ng, npr = int(rng.integers(1, 6)), int(rng.integers(0, 40)), int(rng.integers(0, 80))
        if k % 10 == 3:
            ng = 0
        if k % 10 == 7:
            npr = 0
        span = float(rng.choice([2.0, 6.0, 12.0]))
        g = rng.uniform(0, span, (ng, 2))
        p = np.r_[g[: npr // 2] + rng.normal(0, 0.6, (min(ng, npr // 2), 2)), rng.uniform(0, span, (npr, 2))][:npr]
        if k % 2 == 0:
            g, p = np.round(g * 40) / 40 - 3, np.round(p * 40) / 40 - 3
        s = rng.integers(0, 6, len(p)) / 5 if k % 3 else rng.random(len(p))
        cases.append((rng.integers(0, nf, ng), g, rng.integers(0, nf, len(p)), p, s))
    return cases


# ---- the rule, by hand ---------------------------------------------------------------------
def test_distance_is_the_square_sum_rounded_once():
    rng = np.random.default_rng(5)
    dx = np.r_[np.round(rng.uniform(-4, 4, 3000) * 40) / 40 - np.round(rng.uniform(-4, 4, 3000) * 40) / 40,
               rng.normal(0, 1, 3000) * 10.0 ** rng.integers(-6, 2, 3000)]
    dy = np.r_[np.round(rng.uniform(-4, 4, 3000) * 40) / 40 - np.round(rng.uniform(-4, 4, 3000) * 40) / 40,
               rng.normal(0, 1, 3000) * 10.0 ** rng.integers(-6, 2, 3000)]
    exact = np.array([float(Fraction(a * a) + Fraction(b) * Fraction(b)) for a, b in zip(dx.tolist(), dy.tolist())])
    assert np.array_equal(fused_distance(dx, dy), np.sqrt(exact))
    assert not np.array_equal(plain_distance(dx, dy), np.sqrt(exact))   # two roundings differ somewhere


def test_devkit_distance_rounds_as_this_machines_numpy_norm(monkeypatch):
    """Whichever way OpenBLAS's dot rounds here, devkit_distance gives numpy.linalg.norm's double;
    'other' (neither rounding) asks numpy.linalg.norm pair by pair."""
    rng = np.random.default_rng(3)
    d = np.round(rng.uniform(-4, 4, (3000, 2)) * 40) / 40 - np.round(rng.uniform(-4, 4, (3000, 2)) * 40) / 40
    norm = np.array([np.linalg.norm(np.array(r)) for r in d.tolist()])
    assert nap.norm_rounding() in ("fused", "plain")
    assert np.array_equal(devkit_distance(d[:, 0], d[:, 1]), norm)
    nap.norm_rounding.cache_clear()
    monkeypatch.setattr(nap, "_PROBES", ((0, 0),))          # no probe tells them apart: neither is assumed
    monkeypatch.setattr(nap, "fused_distance", lambda dx, dy: np.full(np.shape(dx), -1.0))
    monkeypatch.setattr(nap, "plain_distance", lambda dx, dy: np.full(np.shape(dx), -1.0))
    try:
        assert nap.norm_rounding() == "other"
        assert np.array_equal(devkit_distance(d[:, 0], d[:, 1]), norm)
    finally:
        nap.norm_rounding.cache_clear()


def test_hand_computed_one_frame():
    # GT (0,0), (10,0); predictions 0.9 at 0.3 m of the first, 0.8 far away, 0.7 at 0.6 m of the second
    r = nuscenes_ap([0, 0], [[0, 0], [10, 0]], [0, 0, 0], [[0.3, 0], [20, 0], [10.6, 0]], [0.9, 0.8, 0.7])
    levels = np.arange(11, 101) / 100

    def ap(prec_at):
        return 100 * np.mean([max(prec_at(x) - 0.1, 0) for x in levels]) / 0.9

    # 0.5 m: TP, FP, FP: precision 1 up to recall 0.5; at 0.5 itself the last point there (1/3); 0 beyond
    at05 = ap(lambda x: 1.0 if x < 0.5 else 1 / 3 if x == 0.5 else 0.0)
    # 1 m and more: TP, FP, TP: at recall 0.5 the precision of its last point (1/2), then linear to 2/3 at 1
    at1 = ap(lambda x: 1.0 if x < 0.5 else 0.5 + (x - 0.5) / 0.5 * (2 / 3 - 0.5))
    assert r["AP@0.5"] == pytest.approx(at05, abs=TOL) and r["AP@0.5"] == pytest.approx(43.6214, abs=1e-4)
    for k in ("AP@1", "AP@2", "AP@4"):
        assert r[k] == pytest.approx(at1, abs=TOL)
    assert r["mAP"] == pytest.approx((at05 + 3 * at1) / 4, abs=TOL)


def test_a_distance_equal_to_the_threshold_is_no_match():
    r = nuscenes_ap([0], [[0.0, 0.0]], [0], [[0.5, 0.0]], [1.0])
    assert r["AP@0.5"] == 0.0 and r["AP@1"] == pytest.approx(100.0, abs=TOL)


def test_equal_scores_go_to_the_later_prediction_first():
    # one GT; a near and a far prediction with the same score: the devkit takes the later one first
    near_first = nuscenes_ap([0], [[0, 0]], [0, 0], [[0.1, 0], [3, 0]], [0.5, 0.5])
    near_last = nuscenes_ap([0], [[0, 0]], [0, 0], [[3, 0], [0.1, 0]], [0.5, 0.5])
    levels = np.arange(11, 101) / 100
    # TP then FP: precision 1 below recall 1; at recall 1 the last point's precision, 1/2
    assert near_last["AP@0.5"] == pytest.approx(100 * np.mean(np.where(levels < 1, 0.9, 0.4)) / 0.9, abs=TOL)
    # FP then TP: precision linear from 0 (recall 0) to 1/2 (recall 1)
    assert near_first["AP@0.5"] == pytest.approx(100 * np.mean(np.maximum(0.5 * levels - 0.1, 0)) / 0.9, abs=TOL)
    # across frames the list is frame by frame: the later frame's prediction comes first
    across = nuscenes_ap([0], [[0, 0]], [0, 1], [[0.1, 0], [0, 0]], [0.5, 0.5], frames=[0, 1])
    assert across["AP@0.5"] == near_first["AP@0.5"]


def test_no_gt_no_predictions_and_no_match_give_zero():
    assert all(v == 0.0 for v in nuscenes_ap([], [], [0], [[0, 0]], [1.0]).values())
    assert all(v == 0.0 for v in nuscenes_ap([0], [[0, 0]], [], [], []).values())
    assert all(v == 0.0 for v in nuscenes_ap([0], [[0, 0]], [0], [[9, 9]], [1.0]).values())


def test_unit_scales_the_thresholds():
    g, p = np.array([[0, 0], [500, 500]]), np.array([[0.7, 0], [503, 500]])     # 0.7 and 3 apart
    as_m = nuscenes_ap([0, 0], g, [0, 0], p, [0.9, 0.8])
    cm = nuscenes_ap([0, 0], g / 100, [0, 0], p / 100, [0.9, 0.8], unit="cm")
    cells = nuscenes_ap([0, 0], g * 0.025, [0, 0], p * 0.025, [0.9, 0.8], unit="cells")
    assert as_m == pytest.approx(cm, abs=TOL) and as_m == pytest.approx(cells, abs=TOL)
    assert as_m["AP@0.5"] == 0 and 0 < as_m["AP@2"] < as_m["AP@4"] == pytest.approx(100, abs=TOL)
    with pytest.raises(UsageError, match="bad nuScenes unit"):
        nuscenes_ap([0], [[0, 0]], [0], [[0, 0]], [1.0], unit="km")


# ---- in mvbench eval -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def scored_file(tmp_path_factory, predictions_root):
    """MVDet's released Wildtrack test file with seeded scores rounded to 3 decimals (many ties)."""
    a = np.loadtxt(predictions_root / "mvdet_wildtrack" / "test-demo.txt")
    s = np.random.default_rng(0).random(len(a)).round(3)
    p = tmp_path_factory.mktemp("nusc") / "test.txt"
    np.savetxt(p, np.column_stack([a, s]), fmt=["%d", "%d", "%d", "%.3f"])
    return p


def _eval(*preds, **kw):
    from conftest import need_data

    from mvbench.evaluation.run import evaluate_files
    kw.setdefault("bootstrap", 0)
    return evaluate_files([str(p) for p in preds], root=str(need_data("wildtrack")), **kw)


def _arrays(report):
    """GT and the scored predictions as the report scored them."""
    gt, c = report.gt, report.methods[0].columns
    return (gt.frame.to_numpy(), gt[["x", "y"]].to_numpy(), np.asarray(c["frame"]),
            np.column_stack([c["x"], c["y"]]), np.asarray(c["score"]))


def test_scored_json_has_the_block_and_the_table_its_map(scored_file):
    from mvbench.evaluation.report import table

    rep = _eval(scored_file, score_column=4)
    d = rep.document()
    block = d["methods"][0]["nuscenes"]
    assert list(block) == list(KEYS)
    assert block == pytest.approx(nuscenes_ap(*_arrays(rep)), abs=TOL)
    assert block["AP@0.5"] == pytest.approx(87.6384, abs=1e-4)          # COCO-style AP@0.5: 89.3954
    assert d["methods"][0]["metrics"]["AP"] == pytest.approx(89.3954, abs=1e-4)
    assert "nuscenes_unit" not in d["settings"]
    assert f"nuScenes mAP {block['mAP']:.1f};" in table(rep)


def test_unscored_file_has_no_block(predictions_root):
    d = _eval(predictions_root / "mvdet_wildtrack" / "test-demo.txt").document()
    assert "nuscenes" not in d["methods"][0] and "nuscenes_unit" not in d["settings"]


def test_nuscenes_unit_option_is_recorded_and_checked(scored_file):
    from mvbench.evaluation.report import table

    rep = _eval(scored_file, score_column=4, nuscenes_unit="cm")
    d = rep.document()
    assert d["settings"]["nuscenes_unit"] == "cm" and d["command"].endswith("--nuscenes-unit cm")
    assert d["methods"][0]["nuscenes"] == pytest.approx(nuscenes_ap(*_arrays(rep), unit="cm"), abs=TOL)
    assert "(thresholds in cm)" in table(rep)
    from mvbench.evaluation.run import evaluate_files
    from mvbench.leaderboard.reeval import eval_options
    again = evaluate_files([str(scored_file)], eval_options(d, [], scored_file.parent / "run.json")).document()
    assert again["settings"] == d["settings"] and again["methods"][0]["nuscenes"] == d["methods"][0]["nuscenes"]
    with pytest.raises(UsageError, match="bad nuScenes unit"):
        _eval(scored_file, score_column=4, nuscenes_unit="inch")


# ---- nuScenes result files (EarlyBird's mAP_pred.json / mAP_gt.json) --------------------------
def _earlybird_files(d: Path, wildtrack) -> tuple[Path, Path]:
    """Result files as EarlyBird's main.py writes them on Wildtrack: centimetres without Wildtrack's
    origin (2.5 x the cell index, axes as its loader names them), 60 float32 peaks per frame in
    descending score (a fifth at one shared score), the GT's third person of each frame left in its
    raw cells (EarlyBird's grid_x = pos // 480, grid_y = pos % 480)."""
    gt = wildtrack.ground_truth("test")
    rng = np.random.default_rng(3)
    box = {"size": [50, 50, 180], "rotation": [0, 0, 0, 0], "velocity": [0, 0], "detection_name": "pedestrian",
           "attribute_name": ""}
    res_p, res_g = {}, {}
    f32 = np.float32
    for f in sorted(set(gt.frame.tolist())):
        g = gt[gt.frame == f]
        cells = np.column_stack([np.round((g.y.to_numpy() + 9) / 0.025), np.round((g.x.to_numpy() + 3) / 0.025)])
        res_g[str(f)] = [{**box, "sample_token": str(f), "detection_score": 1, "translation":
                          ([float(a), float(b)] if k == 2 else [float(f32(2.5) * f32(b)), float(f32(2.5) * f32(a))]) + [90]}
                         for k, (a, b) in enumerate(cells)]
        ref = np.r_[cells + rng.normal(0, 1.0, cells.shape), rng.uniform(0, [1440, 480], (60 - len(cells), 2))].astype(f32)
        sc = np.r_[rng.uniform(0.3, 1, len(cells)), rng.uniform(0, 0.5, 60 - len(cells))].astype(f32)
        sc[rng.random(60) < 0.2] = f32(0.5)
        res_p[str(f)] = [{**box, "sample_token": str(f), "detection_score": float(sc[i]),
                          "translation": [float(f32(2.5) * ref[i, 1]), float(f32(2.5) * ref[i, 0]), 90]}
                         for i in np.argsort(-sc, kind="stable")]
    meta = {"use_camera": True, "use_lidar": False, "use_radar": False, "use_map": False, "use_external": False}
    p, g = d / "mAP_pred.json", d / "mAP_gt.json"
    p.write_text(json.dumps({"meta": meta, "results": res_p}, indent=4))
    g.write_text(json.dumps({"meta": meta, "results": res_g}, indent=4))
    return p, g


def _eval_earlybird(p, g, json_out=None):
    from mvbench.evaluation.run import evaluate_files
    return evaluate_files([str(p)], format="nuscenes-cm", gt=str(g), gt_format="nuscenes-cm", dataset="wildtrack",
                          nuscenes_unit="cm", no_check=True, bootstrap=0, json_out=json_out)


def test_nuscenes_result_files_are_read_in_their_order(tmp_path, wildtrack):
    p, _ = _earlybird_files(tmp_path, wildtrack)
    df = read_detections(p, "nuscenes-cm")
    doc = json.loads(p.read_text())["results"]
    first = doc["1800"][0]
    assert len(df) == 60 * len(doc) and df.frame.iloc[0] == 1800
    assert (df.x.iloc[0], df.y.iloc[0], df.score.iloc[0]) == (first["translation"][0] / 100,
                                                               first["translation"][1] / 100, first["detection_score"])
    assert read_detections(p, "nuscenes").x.iloc[0] == first["translation"][0]
    # cm counted from Wildtrack's origin: the GT file is mvbench's test GT, less the misplaced third person
    _, g = _earlybird_files(tmp_path, wildtrack)
    world = read_detections(g, "nuscenes", unit="cell=0.01", origin=(-3.0, -9.0))
    ours = wildtrack.ground_truth("test")
    third = world.groupby("frame").cumcount().to_numpy() == 2
    assert len(world) == len(ours)
    assert np.allclose(world[["x", "y"]].to_numpy()[~third], ours[["x", "y"]].to_numpy()[~third], atol=1e-6)
    assert not np.allclose(world[["x", "y"]].to_numpy()[third], ours[["x", "y"]].to_numpy()[third], atol=0.1)


def test_bad_nuscenes_files_name_the_record(tmp_path):
    bad = tmp_path / "r.json"
    for doc, msg in [({"results": {"scene-1": []}}, "is not a frame number"),
                     ({"results": {"3": [{"translation": ["a", 0, 0], "detection_score": 1}]}}, "translation x"),
                     ({"results": {"3": [{"translation": [0, 0, 0]}, {"translation": [1, 0, 0], "detection_score": 1}]}},
                      "without detection_score"),
                     ({"meta": {}}, "no 'results' object")]:
        bad.write_text(json.dumps(doc))
        with pytest.raises(FormatError, match=msg):
            read_detections(bad, "nuscenes")
    bad.write_text(json.dumps({"results": {}}))
    with pytest.raises(FormatError) as e:
        read_detections(bad, "auto")
    assert "--format nuscenes" in str(e.value.hint)


# ---- the devkit itself -------------------------------------------------------------------------
def test_devkit_distance_is_the_devkits_bit_for_bit(tmp_path):
    """The devkit's interpreter (its own numpy 1.x) and mvbench's numpy round alike on this machine."""
    rng = np.random.default_rng(11)
    a = np.round(rng.uniform(-3, 9, (4000, 2)) * 40) / 40
    b = np.r_[a[:2000] + np.round(rng.uniform(-4, 4, (2000, 2)) * 40) / 40, a[2000:] + rng.normal(0, 1, (2000, 2))]
    ref = devkit({"mode": "norm", "cases": [[q, p] for p, q in zip(a.tolist(), b.tolist())]}, tmp_path)["result"]
    assert np.array_equal(devkit_distance(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]), np.array(ref))


def test_random_and_tied_cases_equal_the_devkit(tmp_path):
    cases = _random_cases(120, seed=2)
    cases.append(([0, 1], [[0, 0], [1, 1]], [], np.zeros((0, 2)), []))                    # an empty method
    cases.append(([0, 1], [[0, 0], [1, 1]], [0, 1, 1], [[9, 9], [7, 7], [1, 6]], [0.5, 0.5, 0.1]))  # no match
    job = {"mode": "points", "cases": [{"gt": _rows(c[0], c[1]), "pred": _rows(c[2], c[3], c[4])} for c in cases]}
    ref = devkit(job, tmp_path)["result"]
    for c, r in zip(cases, ref):
        assert _ours(c) == pytest.approx(r, abs=TOL)
    assert ref[-1] == [0.0] * 5 and ref[-2] == [0.0] * 5


def test_real_scored_file_equals_the_devkit(tmp_path, scored_file):
    rep = _eval(scored_file, score_column=4)
    gf, gxy, pf, pxy, s = _arrays(rep)
    ref = devkit({"mode": "points", "cases": [{"gt": _rows(gf, gxy), "pred": _rows(pf, pxy, s)}]}, tmp_path)["result"][0]
    assert [rep.document()["methods"][0]["nuscenes"][k] for k in KEYS] == pytest.approx(ref, abs=TOL)


def test_earlybird_result_files_give_the_devkits_map(tmp_path, wildtrack):
    """`mvbench eval mAP_pred.json --format nuscenes-cm --gt mAP_gt.json ... --nuscenes-unit cm` is
    EarlyBird's logged detect/mAP_3D: its evaluator's loader, accumulate and calc_ap on the same files."""
    p, g = _earlybird_files(tmp_path, wildtrack)
    ref = devkit({"mode": "files", "cases": [[str(p), str(g)]]}, tmp_path)["result"][0]
    block = _eval_earlybird(p, g).document()["methods"][0]["nuscenes"]
    assert [block[k] for k in KEYS] == pytest.approx(ref, abs=TOL)
    assert 0 < ref[-1] < 100
