"""mvbench demo: synthetic set -> predictions -> mvbench eval -> pictures, end to end."""
from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("cv2")
pytest.importorskip("matplotlib")

from mvbench.datasets import load_dataset  # noqa: E402
from mvbench.demo.pipeline import default_methods, demo, predict, predict_geometric, predict_votes  # noqa: E402
from mvbench.evaluation import evaluate  # noqa: E402

SMALL = {"rig": "wildtrack", "frames": 20, "people": 12, "outside": 4, "scale": 0.25, "seed": 0,
         "image_format": "jpg"}


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "mvbench-demo"
    lines = []
    res = demo(out, bootstrap=200, echo=lines.append, synth_args=SMALL)
    return out, res, "\n".join(lines)


def test_demo_prints_the_four_metrics_with_confidence_intervals(ran):
    out, res, text = ran
    for word in ("MODA", "MODP", "precision", "recall", "95% CI"):
        assert word in text
    doc = json.loads((out / "eval.json").read_text())
    assert {m["name"] for m in doc["methods"]} == set(default_methods())
    for m in doc["methods"]:
        # the demo's CSVs carry a score: mvbench eval adds AP and mAP (docs/scored.md)
        assert set(m["metrics"]) == {"MODA", "MODP", "precision", "recall", "AP", "AP@0.25", "AP@0.5", "AP@1", "mAP"}
        assert m["threshold"]["protocol"] == "unknown"
        assert m["ci"]["MODA"][0] <= m["metrics"]["MODA"] <= m["ci"]["MODA"][1]
        assert m["name"] in text


def test_demo_runs_the_mvchm_baseline_when_torch_is_there(ran):
    pytest.importorskip("torch")
    out, res, text = ran
    assert default_methods()[0] == "mvchm-baseline"
    assert (out / "mvchm-demo-run" / "model.pt").is_file()
    assert len(res["report"].methods) == 2 and "P(" in text or "p_a_better" in (out / "eval.json").read_text()


def test_demo_writes_everything_and_says_where(ran):
    out, res, text = ran
    for key in ("data", *(f"predictions ({m})" for m in default_methods()), "scores", "bev", "overlay"):
        p = res["paths"][key]
        assert p.exists() and str(p) in text
    assert res["paths"]["bev"].stat().st_size > 10_000 and res["paths"]["overlay"].stat().st_size > 10_000
    ds = load_dataset(res["paths"]["data"])
    assert ds.kind == "wildtrack+" and len(ds.split("test")) == 2


def test_demo_reuses_its_cached_dataset(ran):
    out, res, _ = ran
    marker = (out / "data" / "mvbench_synth.json").stat().st_mtime_ns
    scores = (out / "eval.json").read_bytes()
    lines = []
    demo(out, bootstrap=200, echo=lines.append, synth_args=SMALL, force=True)   # the fixture's run again
    assert any("cached" in s for s in lines)
    assert (out / "data" / "mvbench_synth.json").stat().st_mtime_ns == marker
    assert (out / "eval.json").read_bytes() == scores                          # same run, same bytes


def test_demo_scores_match_mvbench_eval_on_the_written_file(ran):
    out, res, _ = ran
    from mvbench.evaluation.run import evaluate_files
    for m in res["report"].methods:
        rep = evaluate_files([str(res["paths"][f"predictions ({m.name})"])], root=str(res["paths"]["data"]), bootstrap=0)
        np.testing.assert_equal(rep.methods[0].result.metrics, m.result.metrics)  # NaN == NaN here


def test_geometric_baseline_is_near_perfect_on_clean_boxes(ran):
    out, res, _ = ran
    ds = load_dataset(res["paths"]["data"])
    frames = ds.frames
    clean = {"jitter": 0.0, "miss": 0.0, "false": 0.0}
    r = evaluate(ds.ground_truth("all"), predict_votes(ds, frames, noise=clean), frames=frames)
    assert r.metrics["MODA"] > 90 and r.metrics["precision"] > 95
    noisy = evaluate(ds.ground_truth("all"), predict(ds, frames), frames=frames)
    assert 30 < noisy.metrics["MODA"] < r.metrics["MODA"]  # the noise is not free
    assert np.isfinite(noisy.metrics["MODP"])
    r2 = evaluate(ds.ground_truth("all"), predict_geometric(ds, frames, noise=clean), frames=frames)
    assert r2.metrics["precision"] > 90


def test_demo_tracks_its_predictions_and_prints_the_tracking_table(ran):
    out, res, text = ran
    from mvbench.tracking.eval_files import evaluate_tracks
    from mvbench.tracking.metrics import METRIC_KEYS
    for word in ("mvbench eval --track", "MOTA", "IDF1", "HOTA", "radius 1.0 m"):
        assert word in text
    assert (out / "eval_tracks.json").is_file()
    doc = res["tracking"].document()          # (a later test re-runs the demo into the same folder)
    assert {m["name"] for m in doc["methods"]} == set(default_methods())
    for m in default_methods():
        t = res["paths"][f"tracks ({m})"]
        assert t.is_file() and str(t) in text
        again = evaluate_tracks([str(t)], root=str(res["paths"]["data"]), split="test", bootstrap=0)
        mine = next(d for d in doc["methods"] if d["name"] == m)
        assert set(mine["metrics"]) == set(METRIC_KEYS)
        assert mine["metrics"]["IDF1"] == pytest.approx(again.methods[0].metrics["IDF1"])


def test_bev_plot_stacks_the_labels_of_cameras_on_one_pole():
    from mvbench.evaluation.plots import CameraMark, _cameras
    from mvbench.extras import pyplot

    plt = pyplot()
    fig, ax = plt.subplots()
    fov = np.zeros((3, 2))
    _cameras(ax, [CameraMark("CVLab1", (0.0, 0.0), fov), CameraMark("CVLab4", (0.3, 0.2), fov),
                  CameraMark("IDIAP1", (20.0, 5.0), fov)])
    offs = {t.get_text(): t.xyann for t in ax.texts}
    assert offs["CVLab1"] != offs["CVLab4"] and offs["IDIAP1"] == offs["CVLab1"]
    plt.close(fig)
