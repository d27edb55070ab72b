"""Baseline: a model trained on too little data validates at MODA 0 with no
detection at any threshold; `baseline train` keeps it as model.pt and says so loudly, and
`baseline predict` warns when its checkpoint never detected anything (tiny config)."""
from __future__ import annotations

import json

import pytest

torch = pytest.importorskip("torch")

from mvbench.baseline.checkpoint import detected_nothing, load_checkpoint, save_checkpoint  # noqa: E402
from clirun import run  # noqa: E402




@pytest.fixture(scope="module")
def blind_run(tmp_path_factory, wildtrack_root):
    out = tmp_path_factory.mktemp("blind") / "run"
    import contextlib
    import io
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        rc = run(["baseline", "train", str(wildtrack_root), "--out", str(out), "--config", "tiny", "--epochs", "2",
                  "--no-appearance", "--standing-point", "bottom", "--max-frames", "4", "--quiet", "--threads", "1"])
    assert rc == 0
    return out, err.getvalue()


def test_train_warns_loudly_when_the_kept_model_never_detected_anything(blind_run):
    out, err = blind_run
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert all(r["val"]["max_detections"] == 0 and r["val"]["MODA"] == 0 for r in log), log
    warn = [ln for ln in err.splitlines() if ln.startswith("mvbench: warning: model.pt")]
    assert len(warn) == 1, err
    assert "detected nothing" in warn[0] and "likely cause: too little training" in warn[0]
    assert "4 training frame(s), 2 epoch(s)" in warn[0] and "--max-frames" in warn[0]
    assert detected_nothing(load_checkpoint(out / "model.pt")["val"])


def test_predict_warns_when_its_checkpoint_never_detected_anything(blind_run, wildtrack_root, tmp_path, capsys):
    from mvbench.baseline.predict import baseline_predict
    out, _ = blind_run
    capsys.readouterr()
    baseline_predict(wildtrack_root, out / "model.pt", frames=[1800])
    err = capsys.readouterr().err
    assert "mvbench: warning:" in err and "model.pt" in err and "detected nothing" in err


def test_predict_is_silent_for_a_checkpoint_that_detected_something(blind_run, wildtrack_root, tmp_path, capsys):
    from mvbench.baseline.predict import baseline_predict
    out, _ = blind_run
    ck = load_checkpoint(out / "model.pt")
    ck["val"] = {**ck["val"], "max_detections": 12, "N_pred": 12, "MODA": 35.0, "recall": 40.0}
    save_checkpoint(ck, tmp_path / "seeing.pt")
    capsys.readouterr()
    baseline_predict(wildtrack_root, tmp_path / "seeing.pt", frames=[1800])
    assert "detected nothing" not in capsys.readouterr().err


def test_detected_nothing_reads_new_and_old_validation_records():
    assert detected_nothing({"max_detections": 0, "MODA": 0.0})
    assert not detected_nothing({"max_detections": 3, "MODA": 0.0, "recall": 0.0})
    # runs written before max_detections: no prediction at the kept threshold, or MODA 0 with recall 0
    assert detected_nothing({"N_pred": 0, "MODA": 0.0, "recall": 0.0})
    assert detected_nothing({"MODA": 0.0, "recall": 0.0})
    assert not detected_nothing({"MODA": 12.0, "recall": 30.0, "N_pred": 40})
    assert not detected_nothing(None)
