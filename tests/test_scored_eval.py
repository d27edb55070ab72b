"""`mvbench eval` on scored detection files: scores travel, AP in the JSON, the threshold
protocol, the oracle, --plot-curves, the paired comparison at the protocol thresholds, the
leaderboard's protocol column, and files without scores left exactly as they were."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from mvbench.errors import FormatError, OutputExistsError, UsageError
from mvbench.evaluation.run import evaluate_files
from mvbench.evaluation.scoring import evaluate


@pytest.fixture(scope="module")
def scored_files(tmp_path_factory, wildtrack, predictions_root):
    """MVDet's released Wildtrack test file with seeded scores (text 'frame gx gy score' and CSV), and
    a validation CSV on the last 10 % of the train split (noisy GT, random scores, low-score false peaks)."""
    d = tmp_path_factory.mktemp("scored")
    a = np.loadtxt(predictions_root / "mvdet_wildtrack" / "test-demo.txt")
    rng = np.random.default_rng(0)
    s = rng.random(len(a)).round(3)
    np.savetxt(d / "test.txt", np.column_stack([a, s]), fmt=["%d", "%d", "%d", "%.3f"])
    np.savetxt(d / "plain.txt", a, fmt="%d")
    xy = wildtrack.grid.cell_to_xy(a[:, 1:3])
    pd.DataFrame({"frame": a[:, 0].astype(int), "x": xy[:, 0], "y": xy[:, 1], "score": s}).to_csv(d / "test.csv", index=False)
    pd.DataFrame({"frame": a[:, 0].astype(int), "x": xy[:, 0], "y": xy[:, 1],
                  "score": rng.random(len(a)).round(2)}).to_csv(d / "other.csv", index=False)
    gt = wildtrack.ground_truth("train")
    n = len(gt)
    val = pd.DataFrame({"frame": np.r_[gt.frame.to_numpy(), gt.frame.to_numpy()[:400]],
                        "x": np.r_[gt.x.to_numpy() + rng.normal(0, 0.1, n), rng.uniform(-3, 9, 400)],
                        "y": np.r_[gt.y.to_numpy() + rng.normal(0, 0.1, n), rng.uniform(-9, 26, 400)],
                        "score": np.r_[0.3 + 0.7 * rng.random(n), 0.5 * rng.random(400)].round(3)})
    val.to_csv(d / "val.csv", index=False)
    return d


def _doc(*preds, **kw):
    from conftest import need_data
    kw.setdefault("bootstrap", 0)
    return evaluate_files([str(p) for p in preds], root=str(need_data("wildtrack")), **kw)


# ---- scores travel -------------------------------------------------------------------------
def test_score_column_reads_the_score_of_a_text_file(scored_files):
    from mvbench.evaluation.files.readers import read_detections
    df = read_detections(scored_files / "test.txt", "mvdet", score_column=4)
    raw = np.loadtxt(scored_files / "test.txt")
    assert list(df.columns[:4]) == ["frame", "x", "y", "score"]
    assert df["score"].tolist() == raw[:, 3].tolist()
    assert "score" not in read_detections(scored_files / "plain.txt", "mvdet").columns


def test_score_column_refuses_the_frame_or_a_coordinate_and_non_numbers():
    from mvbench.evaluation.files.layouts import resolve_layout
    for bad in (1, 2, 3, 0, "x", True):
        with pytest.raises(UsageError):
            resolve_layout("mvdet", score_column=bad)
    lay = resolve_layout("mvrpn-gt", score_column=5)
    assert lay.ncols == 5 and lay.score_col == 4 and "score" in lay.describe()
    assert resolve_layout("csv", score_column=4).score_col is None      # CSV names its score column


def test_score_column_on_a_three_column_file_names_the_line(tmp_path):
    from mvbench.evaluation.files.readers import read_detections
    p = tmp_path / "d.txt"
    p.write_text("1800 10 20\n")
    with pytest.raises(FormatError, match="3 columns"):
        read_detections(p, "mvdet", score_column=4)


def test_four_column_text_without_score_column_hints_at_it(tmp_path):
    from mvbench.evaluation.files.readers import read_detections
    p = tmp_path / "d.txt"
    p.write_text("1800 10 20 0.5\n")
    with pytest.raises(FormatError) as e:
        read_detections(p, "mvdet")
    assert "--score-column 4" in str(e.value.hint)


def test_text_writer_keeps_the_score_as_a_fourth_column(tmp_path, wildtrack):
    from mvbench.evaluation.files.readers import read_detections
    from mvbench.evaluation.files.writers import write_detections
    xy = wildtrack.grid.cell_to_xy(np.array([[10, 20], [30, 40]]))
    df = pd.DataFrame({"frame": [1800, 1805], "x": xy[:, 0], "y": xy[:, 1], "score": [0.25, 0.125]})
    write_detections(df, tmp_path / "d.txt", "mvdet", grid=wildtrack.grid, text_score=True)
    back = read_detections(tmp_path / "d.txt", "mvdet", wildtrack.grid, score_column=4)
    assert back["score"].tolist() == [0.25, 0.125]
    assert np.allclose(back[["x", "y"]].to_numpy(), xy)


def test_predict_all_scores_and_threshold_exclude_each_other(tmp_path):
    from mvbench.baseline.predict import baseline_predict
    with pytest.raises(UsageError, match="--all-scores and --threshold"):
        baseline_predict(tmp_path, ckpt=tmp_path / "model.pt", threshold=0.5, all_scores=True)


def test_split_train_val_lives_with_the_splits():
    from mvbench.baseline.train import split_train_val as from_baseline
    from mvbench.datasets.layout import VAL_FRACTION, split_train_val
    assert from_baseline is split_train_val and VAL_FRACTION == 0.1
    assert split_train_val(list(range(0, 1800, 5)))[1] == list(range(1620, 1800, 5))


# ---- AP and the protocol in the JSON ----------------------------------------------------
def test_unscored_file_json_has_no_scored_keys(scored_files):
    d = _doc(scored_files / "plain.txt").document()
    m = d["methods"][0]
    assert set(m["metrics"]) == {"MODA", "MODP", "precision", "recall"}
    assert not {"threshold", "oracle", "curve", "at_threshold"} & set(m)
    assert not {"threshold", "threshold_protocol", "threshold_from", "val_frames", "score_column"} & set(d["settings"])
    assert d["command"].endswith(" --bootstrap 0") and "--score-column" not in d["command"]


def test_scored_file_gets_ap_map_curve_oracle_and_unknown_protocol(scored_files):
    from mvbench.evaluation.scored.ap import ORACLE_LABEL
    text = _doc(scored_files / "test.txt", score_column=4).document()
    csv = _doc(scored_files / "test.csv").document()
    for d in (text, csv):
        m = d["methods"][0]
        assert {"AP", "AP@0.25", "AP@0.5", "AP@1", "mAP"} <= set(m["metrics"])
        assert m["metrics"]["AP"] == m["metrics"]["AP@0.5"]
        assert m["threshold"] == {"protocol": "unknown", "value": None, "val_file": None, "val_frames": None}
        assert m["oracle"]["label"] == ORACLE_LABEL
        assert m["curve"]["MODA"][-1] == m["metrics"]["MODA"]          # unknown: every prediction kept
        assert d["settings"]["threshold_protocol"] == "unknown"
    assert text["methods"][0]["metrics"] == pytest.approx(csv["methods"][0]["metrics"], rel=1e-12)


def test_fixed_threshold_metrics_are_strict_evaluate_of_the_kept_predictions(scored_files, wildtrack):
    rep = _doc(scored_files / "test.csv", threshold=0.4)
    m = rep.methods[0]
    from mvbench.evaluation.files.textparse import pandas_float_options
    df = pd.read_csv(scored_files / "test.csv", **pandas_float_options())     # floats as mvbench reads them
    want = evaluate(wildtrack.ground_truth("test"), df[df.score >= 0.4], frames=wildtrack.split("test"))
    assert m.result.counts == want.counts and m.result.metrics == want.metrics
    d = rep.document()["methods"][0]
    assert d["threshold"]["protocol"] == "fixed" and d["threshold"]["value"] == 0.4
    assert {k: d["at_threshold"][k] for k in want.counts} == want.counts
    assert rep.settings["threshold"] == 0.4 and rep.settings["threshold_protocol"] == "fixed"
    assert "--threshold 0.4" in rep.command


def test_bootstrap_adds_the_ap_ci_beside_the_others(scored_files):
    d = _doc(scored_files / "test.csv", bootstrap=50).document()["methods"][0]
    lo, hi = d["ci"]["AP"]
    assert lo <= d["metrics"]["AP"] <= hi and set(d["ci"]) == {"MODA", "MODP", "precision", "recall", "AP"}


def test_validation_threshold_is_chosen_on_the_last_tenth_of_train(scored_files, wildtrack):
    from mvbench.evaluation.scored.ap import choose_threshold, threshold_curve
    from mvbench.fileio import sha256_file
    val = pd.read_csv(scored_files / "val.csv")
    frames = wildtrack.split("train")[-36:]
    gt = wildtrack.ground_truth(frames)
    c = threshold_curve(gt.frame, gt[["x", "y"]].to_numpy(), val.frame, val[["x", "y"]].to_numpy(), val.score,
                        frames=frames, extra_frames="drop")
    rep = _doc(scored_files / "test.csv", threshold_from=[str(scored_files / "val.csv")])
    rec = rep.document()["methods"][0]["threshold"]
    assert rec == {"protocol": "validation", "value": choose_threshold(c),
                   "val_file": sha256_file(scored_files / "val.csv"), "val_frames": frames}
    assert rep.settings["threshold_protocol"] == "validation" and rep.settings["val_frames"] == frames
    df = pd.read_csv(scored_files / "test.csv")
    want = evaluate(wildtrack.ground_truth("test"), df[df.score >= rec["value"]], frames=wildtrack.split("test"))
    assert rep.methods[0].result.counts == want.counts


def test_validation_threshold_never_depends_on_the_test_file(scored_files):
    a = _doc(scored_files / "test.csv", threshold_from=[str(scored_files / "val.csv")]).document()
    b = _doc(scored_files / "other.csv", threshold_from=[str(scored_files / "val.csv")]).document()
    assert a["methods"][0]["threshold"] == b["methods"][0]["threshold"]


def test_val_frames_option_and_its_overlap_with_the_test_split(scored_files):
    d = _doc(scored_files / "test.csv", threshold_from=[str(scored_files / "val.csv")], val_frames="1500:1595")
    assert d.document()["methods"][0]["threshold"]["val_frames"] == list(range(1500, 1600, 5))
    assert "--val-frames 1500:1595" in d.command
    with pytest.raises(UsageError, match="also scored"):
        _doc(scored_files / "test.csv", threshold_from=[str(scored_files / "val.csv")], val_frames="1790:1805")


def test_scored_options_are_checked(scored_files):
    val = str(scored_files / "val.csv")
    with pytest.raises(UsageError, match="exclude each other"):
        _doc(scored_files / "test.csv", threshold=0.5, threshold_from=[val])
    with pytest.raises(UsageError, match="--val-frames needs --threshold-from"):
        _doc(scored_files / "test.csv", val_frames="1500:1595")
    with pytest.raises(UsageError, match="compat strict"):
        _doc(scored_files / "test.csv", threshold=0.5, compat="matlab")
    with pytest.raises(UsageError, match="no score column"):
        _doc(scored_files / "plain.txt", threshold=0.5)
    with pytest.raises(UsageError, match="bad --threshold"):
        _doc(scored_files / "test.csv", threshold="high")
    with pytest.raises(UsageError, match="NAME=PATH"):
        _doc(scored_files / "test.csv", threshold_from=[val, f"x={val}"])


def test_scores_are_noted_not_used_in_compat_modes(scored_files):
    d = _doc(scored_files / "test.csv", compat="matlab").document()["methods"][0]
    assert "AP" not in d["metrics"] and any("scores not used" in n for n in d["notes"])


def test_paired_comparison_is_at_the_protocol_thresholds(scored_files):
    rep = _doc(f"A={scored_files / 'test.csv'}", f"B={scored_files / 'other.csv'}", threshold=0.5, bootstrap=100)
    assert len(rep.comparisons) == 1
    for m in rep.methods:
        assert m.result.counts["N_pred"] == m.scored["at_threshold"]["N_pred"] < 966
        assert m.result.metrics["MODA"] == m.scored["at_threshold"]["MODA"]


def test_plot_curves_writes_a_png_and_the_table_shows_ap(scored_files, tmp_path):
    pytest.importorskip("matplotlib")  # the images extra (the minimum-versions CI job has none)
    from mvbench.evaluation.report import table
    rep = _doc(scored_files / "test.csv", threshold=0.5, plot_curves=str(tmp_path / "c.png"))
    assert (tmp_path / "c.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    t = table(rep)
    assert "AP " in t and "threshold fixed (--threshold) 0.5" in t and "oracle" in t
    with pytest.raises(OutputExistsError):
        _doc(scored_files / "test.csv", plot_curves=str(tmp_path / "c.png"))      # exists, no force
    with pytest.raises(UsageError):
        _doc(scored_files / "test.csv", plot_curves="-")


def test_thin_curve_keeps_the_ends_and_the_oracle():
    from mvbench.evaluation.scored.run import thin_curve
    c = {"radius": 0.5, "N_gt": 3, "threshold": [1 - i / 5000 for i in range(5000)], "TP": list(range(5000))}
    t = thin_curve(c, c["threshold"][1234], n=100)
    assert t["thinned_from"] == 5000 and len(t["threshold"]) <= 101
    assert t["threshold"][0] == 1 and t["threshold"][-1] == c["threshold"][-1] and c["threshold"][1234] in t["threshold"]
    assert thin_curve(c, None, n=6000) is c


# ---- the leaderboard's protocol column --------------------------------------------------------
def test_leaderboard_shows_each_computed_runs_protocol():
    from types import SimpleNamespace

    from mvbench.leaderboard.render import protocol
    run = lambda s: SimpleNamespace(run=SimpleNamespace(settings=s))     # noqa: E731
    assert protocol(run({"threshold_protocol": "validation"})) == "validation"
    assert protocol(run({"threshold_protocol": "fixed"})) == "fixed"
    assert protocol(run({})) == "unknown"
    assert protocol(SimpleNamespace(run=None)) == "–"


def test_scored_run_reevaluates_with_its_recorded_options(scored_files, tmp_path):
    from mvbench.leaderboard.reeval import eval_options
    d = _doc(scored_files / "test.csv", threshold_from=[str(scored_files / "val.csv")]).document()
    opts = eval_options(d, [], tmp_path / "run.json")
    again = evaluate_files([str(scored_files / "test.csv")], opts, command=d["command"]).document()
    assert again["methods"][0]["threshold"] == d["methods"][0]["threshold"]
    assert again["settings"] == d["settings"]
    json.dumps(again)


def test_mask_filters_gt_and_predictions_before_the_curve(scored_files):
    for mode in ("both", "pred-only"):
        rep = _doc(scored_files / "test.csv", threshold=0.4, mask="default", mask_mode=mode)
        m = rep.methods[0]
        at = m.scored["at_threshold"]
        assert {k: at[k] for k in m.result.counts} == m.result.counts
        assert at["MODA"] == m.result.metrics["MODA"]
    with pytest.raises(UsageError, match="mask-mode ignore"):
        _doc(scored_files / "test.csv", threshold=0.4, mask="default", mask_mode="ignore")
