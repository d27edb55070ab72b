"""`mvbench eval TRACKS... --track`: the command, its API (tracking.eval_files.evaluate_tracks) and
their outputs; errors are one line and exit status 2."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from mvbench.errors import UsageError
from mvbench.tracking.eval_files import evaluate_tracks
from mvbench.tracking.files import write_tracks
from mvbench.tracking.metrics import METRIC_KEYS, score_tracks


def _eval(*args):
    return subprocess.run([sys.executable, "-m", "mvbench", "eval", *map(str, args)], capture_output=True, text=True)


def _walks(n_frames=30, n_ids=6, seed=0, step=5):
    rng = np.random.default_rng(seed)
    fr = np.repeat(np.arange(n_frames) * step, n_ids)
    ids = np.tile(np.arange(1, n_ids + 1), n_frames)
    xy = np.cumsum(rng.normal(0, 0.2, (n_frames, n_ids, 2)), 0) + rng.uniform(0, 10, (1, n_ids, 2))
    return pd.DataFrame({"frame": fr, "id": ids, "x": xy[..., 0].ravel(), "y": xy[..., 1].ravel()})


@pytest.fixture
def files(tmp_path):
    gt = _walks()
    good = gt.assign(x=gt["x"] + 0.05)
    swapped = good.copy()
    late = swapped["frame"] >= 75
    swapped.loc[late & (swapped["id"] == 1), "id"] = 99
    write_tracks(gt, tmp_path / "gt.csv")
    write_tracks(good, tmp_path / "good.csv")
    write_tracks(swapped, tmp_path / "swapped.csv")
    return tmp_path, gt, good, swapped


def test_eval_track_metrics_equal_score_tracks_under_the_stable_json_keys(files):
    d, gt, good, swapped = files
    r = evaluate_tracks([d / "swapped.csv", d / "good.csv"], gt=str(d / "gt.csv"), bootstrap=0,
                        json_out=str(d / "o.json"))
    doc = json.loads((d / "o.json").read_text())
    assert [m["name"] for m in doc["methods"]] == ["good", "swapped"]            # ranked by IDF1
    for m, p in zip(doc["methods"], (good, swapped)):
        assert list(m["metrics"]) == sorted(METRIC_KEYS) or set(m["metrics"]) == set(METRIC_KEYS)
        ref = score_tracks(gt, p, 1.0).metrics
        for k in METRIC_KEYS:
            assert m["metrics"][k] == pytest.approx(ref[k], abs=1e-12), k
    assert doc["settings"]["radius"] == 1.0 and doc["settings"]["track"] is True
    assert doc["command"].endswith("--track")
    assert r.ranked()[0].name == "good"


def test_eval_track_default_radius_is_one_metre_printed_in_the_header_and_radius_overrides(files):
    d, gt, good, _ = files
    r = _eval(d / "good.csv", "--track", "--gt", d / "gt.csv", "--bootstrap", "0")
    assert r.returncode == 0, r.stderr
    assert "radius 1.0 m" in r.stdout.splitlines()[0] and "IDF1" in r.stdout
    r = _eval(d / "good.csv", "--track", "--gt", d / "gt.csv", "--bootstrap", "0", "--radius", "0.03",
              "--json", "-")
    doc = json.loads(r.stdout)
    assert doc["settings"]["radius"] == 0.03 and doc["methods"][0]["metrics"]["IDF1"] == 0.0


def test_eval_without_track_keeps_the_detection_defaults(files, wildtrack_root, predictions_root):
    from mvbench.evaluation.run import evaluate_files
    r = evaluate_files([str(predictions_root / "mvdet_wildtrack" / "test-demo.txt")], root=str(wildtrack_root),
                       bootstrap=0)
    assert r.settings["radius"] == 0.5 and r.settings["block"] == 1
    assert "--radius" not in r.command and "--block" not in r.command


def test_evaluate_files_refuses_track_mode_and_names_the_tracking_function(files):
    from mvbench.evaluation.run import evaluate_files
    d = files[0]
    for kw in ({"track": True}, {"compat": "motmetrics"}):
        with pytest.raises(UsageError, match="evaluate_tracks"):
            evaluate_files([str(d / "good.csv")], gt=str(d / "gt.csv"), **kw)


def test_every_eval_option_is_a_track_option_or_refused_as_detection_only(files):
    """Each option of `mvbench eval` is a field of TrackOptions or Outputs (same default as the
    command: tests/test_api_is_cli.py) or a detection-only one that evaluate_tracks refuses,
    naming its flag, as `eval --track` does."""
    from dataclasses import fields

    from mvbench.cli import cli
    from mvbench.evaluation.options import Outputs
    from mvbench.tracking.options import TrackOptions, detection_only
    cmd = cli.get_command(None, "eval")
    names = {p.name for p in cmd.params if p.name not in cmd.cli_only and not p.required}
    detection = set(detection_only())
    tracking = {f.name for f in fields(TrackOptions)} | {f.name for f in fields(Outputs)} - detection
    assert names == tracking | detection and not tracking & detection
    d = files[0]
    sample = {"axes": "yx", "unit": "cm", "frames": "split-index", "origin": "0,0", "sweep": "0.5",
              "plot_frame": 1800, "score_column": 4, "threshold": 0.5, "threshold_from": ["v.csv"],
              "val_frames": "1:2", "plot_curves": "c.png", "nuscenes_unit": "cm", "cameras": "1,2",
              "gt_visible_in": 2, "by_views": True, "plot_views": "v.png"}
    assert set(sample) == set(detection_only())
    for name, value in sample.items():
        flag = next(o for p in cmd.params if p.name == name for o in p.opts if o.startswith("--"))
        with pytest.raises(UsageError, match=f"^{flag}: only for detection files, not with --track"):
            evaluate_tracks([str(d / "good.csv")], gt=str(d / "gt.csv"), **{name: value})


def test_eval_track_on_real_wildtrack_tracks_matches_the_documented_figures(tmp_path, wildtrack_root,
                                                                          predictions_root):
    from mvbench.tracking.run import track_file
    track_file(predictions_root / "mvdet_wildtrack" / "test-demo.txt", tmp_path / "mvdet.csv", dataset="wildtrack")
    track_file(predictions_root / "mvdet_wildtrack" / "test-demo.txt", tmp_path / "mota_pred.txt",
               dataset="wildtrack", out_format="earlybird")
    r = evaluate_tracks([str(tmp_path / "mvdet.csv"), f"EB={tmp_path / 'mota_pred.txt'}@earlybird"],
                        root=str(wildtrack_root), bootstrap=0)
    for m in r.methods:                       # docs/tracking.md: MVDet test-demo.txt row
        assert round(m.metrics["MOTA"], 1) == 88.9 and round(m.metrics["IDF1"], 1) == 91.7
        assert round(m.metrics["HOTA"], 1) == 77.9 and m.metrics["IDSW"] == 11 and m.n_frames == 40
    assert r.gt_changes == [] and r.settings["split"] == "test"


def test_eval_track_split_all_reports_the_gt_id_jumps(tmp_path, wildtrack_root):
    from mvbench.datasets import load_dataset
    g = load_dataset(wildtrack_root).ground_truth("all")
    write_tracks(g[g["frame"] <= 1200], tmp_path / "p.csv")
    msgs = []
    r = evaluate_tracks([str(tmp_path / "p.csv")], root=str(wildtrack_root), split="all", bootstrap=0,
                        warn=msgs.append)
    assert len(r.gt_changes) == 9 and sum("jumps" in m for m in msgs) == 9
    assert {c["id"] for c in r.gt_changes} >= {358, 370, 612}
    assert r.document()["gt_changes"][0]["kind"] in ("split", "outlier")


def test_eval_track_compat_motmetrics_equals_mot_bev_compat_on_earlybird_files(tmp_path, wildtrack_root,
                                                                             predictions_root):
    from mvbench.datasets import load_dataset
    from mvbench.tracking.compat import mot_bev_compat
    from mvbench.tracking.files import read_tracks
    from mvbench.tracking.run import track_file
    ds = load_dataset(wildtrack_root)
    write_tracks(ds.ground_truth("test").assign(score=1.0), tmp_path / "mota_gt.txt", "earlybird", grid=ds.grid)
    track_file(predictions_root / "mvdet_wildtrack" / "test-demo.txt", tmp_path / "mota_pred.txt",
               dataset="wildtrack", out_format="earlybird")
    r = _eval(tmp_path / "mota_pred.txt", "--track", "--gt", tmp_path / "mota_gt.txt", "--gt-format", "earlybird",
              "--dataset", "wildtrack", "--compat", "motmetrics", "--json", "-")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)["methods"][0]
    ref = mot_bev_compat(read_tracks(tmp_path / "mota_gt.txt", grid=ds.grid, keep_order=True),
                         read_tracks(tmp_path / "mota_pred.txt", grid=ds.grid, keep_order=True), ds.grid)
    assert m["compat_summary"] == pytest.approx(ref, abs=1e-12)
    assert m["metrics"]["MOTA"] == pytest.approx(100 * ref["mota"]) and m["metrics"]["MOTP_m"] == ref["motp"]
    assert m["metrics"]["HOTA"] is None


def test_eval_track_folder_of_methods_csv_and_per_frame(files):
    d, gt, good, swapped = files
    meth = d / "methods"
    meth.mkdir()
    write_tracks(good, meth / "a.csv")
    write_tracks(swapped, meth / "b.json", "json")
    r = _eval(meth, "--track", "--gt", d / "gt.csv", "--bootstrap", "0", "--csv", d / "o.csv",
              "--per-frame", d / "pf.csv")
    assert r.returncode == 0, r.stderr
    rows = pd.read_csv(d / "o.csv")
    assert list(rows["method"]) == ["a", "b"] and list(rows.columns[3:3 + len(METRIC_KEYS)]) == list(METRIC_KEYS)
    pf = pd.read_csv(d / "pf.csv")
    assert len(pf) == 2 * 30 and pf.groupby("method")["gt"].sum().tolist() == [len(gt), len(gt)]
    s = score_tracks(gt, swapped, 1.0)
    assert pf[pf["method"] == "b"]["switches"].sum() == s.metrics["IDSW"]


def test_eval_track_mask_drops_gt_and_predictions_outside(tmp_path, wildtrack_root):
    from mvbench.datasets import load_dataset
    from mvbench.masks.maskfile import resolve_mask
    ds = load_dataset(wildtrack_root)
    g = ds.ground_truth("test")
    far = pd.DataFrame({"frame": g["frame"].unique(), "id": 5000, "x": -30.0, "y": -30.0})   # outside any mask
    write_tracks(pd.concat([g, far], ignore_index=True), tmp_path / "p.csv")
    plain = evaluate_tracks([str(tmp_path / "p.csv")], root=str(wildtrack_root), bootstrap=0).methods[0]
    assert plain.counts["num_false_positives"] == len(far)
    r = evaluate_tracks([str(tmp_path / "p.csv")], root=str(wildtrack_root), mask="default", bootstrap=0)
    m = r.methods[0]
    inside = resolve_mask("default", "wildtrack").contains(g[["x", "y"]].to_numpy())
    assert m.counts["num_false_positives"] == 0 and m.counts["num_objects"] == int(inside.sum())
    assert m.metrics["MOTA"] == 100.0 and r.settings["mask"] and r.settings["mask_mode"] == "both"
    po = evaluate_tracks([str(tmp_path / "p.csv")], root=str(wildtrack_root), mask="default",
                         mask_mode="pred-only", bootstrap=0).methods[0]
    assert po.counts["num_objects"] == len(g) and po.counts["num_false_positives"] == 0
    assert po.counts["num_misses"] == len(g) - int(inside.sum())        # GT outside stays: missed


def test_eval_track_refuses_detection_only_options_and_ignore_mask_mode_in_one_line(files):
    d = files[0]
    for extra in (["--sweep", "0.5"], ["--unit", "cm"], ["--compat", "pyeval"], ["--mask-mode", "ignore"],
                  ["--compat", "motmetrics", "--radius", "0.5"]):
        r = _eval(d / "good.csv", "--track", "--gt", d / "gt.csv", *extra)
        assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, extra


def test_eval_track_same_id_twice_in_a_frame_names_the_line(files):
    d = files[0]
    (d / "bad.csv").write_text("frame,id,x,y\n0,1,0.0,0.0\n0,1,1.0,1.0\n")
    r = _eval(d / "bad.csv", "--track", "--gt", d / "gt.csv", "--bootstrap", "0")
    assert r.returncode == 2 and "bad.csv:3:" in r.stderr and "twice" in r.stderr


def test_eval_track_bootstrap_gives_intervals_and_paired_comparisons(files):
    d = files[0]
    r = evaluate_tracks([str(d / "good.csv"), str(d / "swapped.csv")], gt=str(d / "gt.csv"), bootstrap=20)
    assert r.methods[0].ci and r.comparisons
    lo, hi = r.methods[0].ci["IDF1"]
    assert lo <= hi and {"a", "b", "p_a_better"} <= set(r.comparisons[0])


def test_eval_track_refuses_existing_outputs_before_reading(files):
    d = files[0]
    (d / "o.json").write_text("keep")
    r = _eval(d / "good.csv", "--track", "--gt", d / "gt.csv", "--json", d / "o.json")
    assert r.returncode == 2 and (d / "o.json").read_text() == "keep"


def test_eval_track_compat_motmetrics_on_two_sequence_tracktacular_files_gives_their_overall(tmp_path, wildtrack):
    from mvbench.grid import WILDTRACK_GRID
    from mvbench.tracking.compat import MOTCHALLENGE_METRICS, tracktacular_compat
    from mvbench.tracking.files import read_sequences
    gt = wildtrack.ground_truth("test")
    late = gt[gt["frame"] >= 1900]
    rng = np.random.default_rng(4)
    p1 = gt.assign(x=gt["x"] + rng.normal(0, 0.2, len(gt)))

    def rows(seq, df):
        return "".join(f"{seq},{f},{i},-1,-1,-1,-1,1,{(x + 3) / 0.025:f},{(y + 9) / 0.025:f},-1\n"
                       for f, i, x, y in zip(df["frame"], df["id"], df["x"], df["y"]))
    (tmp_path / "gt.txt").write_text(rows(0, gt) + rows(1, late))
    (tmp_path / "pred.txt").write_text(rows(0, gt) + rows(1, p1))
    r = evaluate_tracks([str(tmp_path / "pred.txt")], gt=str(tmp_path / "gt.txt"), dataset="wildtrack",
                        compat="motmetrics", bootstrap=0)
    ref = tracktacular_compat(read_sequences(tmp_path / "gt.txt", WILDTRACK_GRID),
                              read_sequences(tmp_path / "pred.txt", WILDTRACK_GRID), WILDTRACK_GRID)
    m = r.methods[0]
    for k in MOTCHALLENGE_METRICS:
        assert m.compat_summary[k] == ref["OVERALL"][k], k
    doc = r.document()["methods"][0]
    assert set(doc["sequences"]) == {"0", "1"} and doc["sequences"]["1"]["num_false_positives"] > 0
    assert doc["metrics"]["MOTA"] == pytest.approx(100 * ref["OVERALL"]["mota"])


def test_eval_track_plot_draws_trails(files):
    pytest.importorskip("matplotlib")
    d = files[0]
    r = _eval(d / "good.csv", "--track", "--gt", d / "gt.csv", "--bootstrap", "0", "--plot", d / "t.png")
    assert r.returncode == 0, r.stderr
    assert (d / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_eval_track_recorded_command_keeps_a_radius_or_block_equal_to_the_detection_defaults(files):
    d = files[0]
    r = evaluate_tracks([str(d / "good.csv")], gt=str(d / "gt.csv"), bootstrap=0, radius=0.5, block=1)
    assert "--radius 0.5" in r.command and "--block 1" in r.command and r.command.endswith("--track")
    r = evaluate_tracks([str(d / "good.csv")], gt=str(d / "gt.csv"), bootstrap=0, radius=1.0)
    assert "--radius" not in r.command and "--block" not in r.command


def test_eval_track_split_with_a_gt_file_needs_the_dataset(files):
    d = files[0]
    with pytest.raises(UsageError, match="--split"):
        evaluate_tracks([str(d / "good.csv")], gt=str(d / "gt.csv"), split="test", bootstrap=0)
