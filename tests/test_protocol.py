"""mvbench baseline protocol: GMVD's varying-camera protocol on a tiny model (Wildtrack geometry)."""
from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("matplotlib")
sys.path.insert(0, str(Path(__file__).parent))
from gmvdsets import cli  # noqa: E402
from test_camera_subsets import small_wildtrack  # noqa: E402


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("protocol")
    root = small_wildtrack(d / "wt", 30)
    code, _, err = cli("baseline", "train", root, "--out", d / "run", "--config", "tiny", "--epochs", "1",
                       "--max-frames", "3", "--no-appearance", "--threads", "1", "--quiet")
    assert code == 0, err
    return root, d / "run" / "model.pt", d


@pytest.fixture(scope="module")
def protocol(run):
    root, ckpt, d = run
    code, out, err = cli("baseline", "protocol", root, "--ckpt", ckpt, "--out", d / "prot", "--threads", "1", "--quiet")
    assert code == 0, err
    return d / "prot", json.loads((d / "prot" / "protocol.json").read_text()), out


def test_the_table_has_every_first_k_and_gmvds_subset_under_both_conventions(run, protocol):
    from mvbench.datasets import load_dataset
    out, doc, text = protocol
    ds = load_dataset(run[0])
    rows = {(r["subset"], r["gt"]): r for r in doc["rows"]}
    firsts = [",".join(str(i) for i in range(1, k + 1)) for k in range(1, 8)]
    assert set(rows) == {(s, g) for s in firsts + ["1,3,5,7"] for g in ("all", "seen")}
    assert [r["n_cameras"] for r in doc["rows"] if r["gt"] == "all" and r["family"] == "first k"] == list(range(1, 8))
    n_gt = len(ds.ground_truth("test"))
    for sub in firsts + ["1,3,5,7"]:
        a, s = rows[(sub, "all")], rows[(sub, "seen")]
        idx = [int(c) - 1 for c in sub.split(",")]
        unseen = int((ds.view_counts("test", idx) == 0).sum())
        assert a["N_gt"] == n_gt and a["n_ignored"] == 0                 # the field's: every annotated person
        assert s["n_ignored"] == unseen and s["N_gt"] == n_gt - unseen    # ignored: no test camera sees them
        assert a["detections"] == s["detections"]                          # the same predictions
        for r in (a, s):
            assert r["MODA"] == pytest.approx(100 * (1 - (r["FP"] + r["FN"]) / r["N_gt"]), abs=1e-3)
    assert rows[("1", "seen")]["n_ignored"] > 0 and rows[(firsts[-1], "seen")]["n_ignored"] == 0
    # nested subsets: fewer people unseen as cameras are added
    ign = [rows[(s, "seen")]["n_ignored"] for s in firsts]
    assert ign == sorted(ign, reverse=True)
    assert "1,3,5,7" in text and "MODA all" in text


def test_the_files_agree(protocol):
    out, doc, _ = protocol
    with open(out / "protocol.csv", newline="") as f:
        table = list(csv.DictReader(f))
    assert [(r["subset"], r["gt"]) for r in table] == [(r["subset"], r["gt"]) for r in doc["rows"]]
    assert [float(r["MODA"]) for r in table] == [r["MODA"] for r in doc["rows"]]
    assert (out / "protocol.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in (out / "predictions").iterdir()) == sorted(
        f"cameras-{s.replace(',', '-')}.csv" for s in {r["subset"] for r in doc["rows"]})
    assert doc["frames"] == 3 and doc["cameras"][0] == "CVLab1"


def test_the_ignore_rule_never_charges_what_no_test_camera_sees(run, tmp_path, monkeypatch):
    """A detector that finds exactly the people its test cameras see: MODA 100 under the ignore
    rule, and below it under the field's whenever some person is unseen (fewer cameras)."""
    from mvbench.baseline.predict import Predictor

    def seen_people(self, ds, frame, seed=0, threshold=None):
        a = ds.annotations(frame)
        keep = a.visible & ~np.isnan(a.boxes[:, :, 0]).all(axis=1)
        return ds.grid.pid_to_xy(a.pids[keep]).reshape(-1, 2), np.ones(int(keep.sum()))

    monkeypatch.setattr(Predictor, "predict_frame", seen_people)
    from mvbench.baseline.protocol import baseline_protocol
    doc = baseline_protocol(run[0], ckpt=run[1], out=tmp_path / "p", threads=1, quiet=True, subsets=["6,2"])
    rows = {(r["subset"], r["gt"]): r for r in doc["rows"]}
    assert ("6,2", "all") in rows
    for (sub, gt), r in rows.items():
        if gt != "seen":
            continue
        a = rows[(sub, "all")]
        assert r["MODA"] == 100.0 and r["FP"] == 0 and r["FN"] == 0
        assert r["MODA"] >= a["MODA"]
        if r["n_ignored"]:
            assert a["MODA"] < r["MODA"] and a["FN"] == r["n_ignored"]
    assert any(r["n_ignored"] for r in doc["rows"])


def test_refusals(run, protocol, tmp_path):
    root, ckpt, d = run
    out = protocol[0]
    before = (out / "protocol.csv").read_bytes()
    code, _, err = cli("baseline", "protocol", root, "--ckpt", ckpt, "--out", out)
    assert code == 2 and "exists" in err and "--force" in err
    assert (out / "protocol.csv").read_bytes() == before
    code, _, err = cli("baseline", "protocol", root, "--ckpt", ckpt, "--out", root)
    assert code == 2 and "never replaces an input" in err
    for args, msg in ((["--subset", "1,9"], "camera 9 is out of range"), (["--subset", "3,3"], "given twice"),
                      (["--subset", ""], "an empty camera"), (["--threshold", "2"], "--threshold")):
        code, _, err = cli("baseline", "protocol", root, "--ckpt", ckpt, "--out", tmp_path / "x", *args)
        assert code == 2 and msg in err, err
        assert not (tmp_path / "x" / "protocol.csv").exists()
    code, _, err = cli("baseline", "protocol", root, "--ckpt", tmp_path / "none.pt", "--out", tmp_path / "y")
    assert code == 2
    code, _, err = cli("baseline", "protocol", root, "--ckpt", ckpt, "--out", out, "--force", "--quiet",
                       "--threads", "1")
    assert code == 0 and json.loads((out / "protocol.json").read_text())["rows"] == protocol[1]["rows"]
