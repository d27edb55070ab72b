"""`mvbench eval PRED --root COLLECTION`: per sequence, pooled over every frame of every sequence,
and the mean over sequences (GMVD's figure); pyeval per sequence as GMVD scores; the two-level
bootstrap; prediction files with a sequence column or a folder mirroring the tree; bad input."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from conftest import need_data
from gmvdsets import cli
from test_collections import DETECT, SEQ2, TEST_SEQ, build
from mvbench.datasets.collection import load_collection
from mvbench.evaluation.metrics import METRICS
from mvbench.evaluation.scoring import evaluate
from mvbench.evaluation.statistics import two_level_bootstrap


@pytest.fixture(scope="module")
def coll(tmp_path_factory):
    return build(tmp_path_factory.mktemp("coll"))


def noisy(gt: pd.DataFrame, seed: int, keep: float = 0.9, sigma: float = 0.12, fp: int = 40) -> pd.DataFrame:
    """GT with position noise, some people missed and ``fp`` false positives, with scores."""
    rng = np.random.default_rng(seed)
    p = gt.sample(frac=keep, random_state=seed).copy()
    p["x"] += rng.normal(0, sigma, len(p))
    p["y"] += rng.normal(0, sigma, len(p))
    p["score"] = rng.uniform(0.5, 1.0, len(p))
    extra = p.sample(n=fp, random_state=seed + 1).copy()
    extra["x"] += 3.0
    extra["score"] = rng.uniform(0.0, 0.6, fp)
    out = pd.concat([p, extra]).sort_values(["sequence", "frame"], kind="stable")
    return out[["sequence", "frame", "x", "y", "score"]].reset_index(drop=True)


@pytest.fixture(scope="module")
def preds(coll, tmp_path_factory):
    d = tmp_path_factory.mktemp("preds")
    gt = load_collection(coll).ground_truth("test")
    a, b = noisy(gt, 1), noisy(gt, 2, keep=0.7, sigma=0.2)
    a.to_csv(d / "A.csv", index=False)
    b.to_csv(d / "B.csv", index=False)
    a.drop(columns="score").to_csv(d / "A_noscore.csv", index=False)
    return d, a, b


def run_json(tmp_path, *args):
    out = tmp_path / "r.json"
    code, so, se = cli("eval", *args, "--json", out, "--force")
    assert code == 0, se
    return json.loads(out.read_text()), so, se


def alone(coll, rows: pd.DataFrame, name: str, compat: str = "strict"):
    """The sequence scored by itself: ``evaluate`` on its ground truth (its collection frames;
    pyeval: its whole gt.txt, as GMVD) and its rows of the prediction file."""
    s = load_collection(coll).sequence(name)
    frames = s.test_frames
    gt = s.dataset.ground_truth(frames if compat == "strict" else "all")
    pr = rows[rows["sequence"] == name].drop(columns="sequence").reset_index(drop=True)
    kw = {"frames": frames} if compat == "strict" else {"grid": s.dataset.grid}
    return evaluate(gt, pr, 0.5, compat=compat, **kw)


# ---- the three figures ---------------------------------------------------------------------
def test_each_sequence_scores_as_its_own_dataset_and_pooled_is_the_sum(coll, preds, tmp_path):
    d, a, _ = preds
    doc, _, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--bootstrap", 0)
    m = doc["methods"][0]
    assert [q["sequence"] for q in m["sequences"]] == [SEQ2, TEST_SEQ]
    for q in m["sequences"]:
        r = alone(coll, a.drop(columns="score"), q["sequence"])
        assert q["metrics"] == pytest.approx(r.metrics) and q["counts"] == r.counts
    pooled = {k: sum(q["counts"][k] for q in m["sequences"]) for k in m["counts"]}
    assert m["counts"] == pooled
    assert m["metrics"]["MODA"] == pytest.approx(100 * (1 - (pooled["FN"] + pooled["FP"]) / pooled["N_gt"]))
    for k in METRICS:
        assert m["macro"][k] == pytest.approx(np.mean([q["metrics"][k] for q in m["sequences"]]))
    assert m["macro"]["MODA"] != pytest.approx(m["metrics"]["MODA"])      # different figures on unequal sequences
    assert doc["gt"]["sequences"] == 2 and doc["settings"]["collection"] is True


def test_pyeval_scores_each_sequence_as_mvdets_evaluator_and_averages_them(coll, preds, tmp_path):
    d, a, _ = preds
    doc, so, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--compat", "pyeval", "--bootstrap", 0)
    m = doc["methods"][0]
    for q in m["sequences"]:
        r = alone(coll, a.drop(columns="score"), q["sequence"], "pyeval")
        assert q["metrics"] == pytest.approx(r.metrics) and q["counts"] == r.counts
    assert m["macro"]["MODA"] == pytest.approx(np.mean([q["metrics"]["MODA"] for q in m["sequences"]]))


def test_the_terminal_shows_pooled_mean_and_per_sequence_rows(coll, preds):
    d, _, _ = preds
    code, so, se = cli("eval", d / "A_noscore.csv", "--root", coll, "--bootstrap", 0)
    assert code == 0, se
    assert "A_noscore (pooled)" in so and "A_noscore (mean of 2 sequences)" in so and TEST_SEQ not in so
    code, so, _ = cli("eval", d / "A_noscore.csv", "--root", coll, "--bootstrap", 0, "--per-sequence")
    assert f"A_noscore {TEST_SEQ}" in so and f"A_noscore {SEQ2}" in so


def test_a_folder_mirroring_the_tree_scores_like_the_sequence_column(coll, preds, tmp_path):
    d, a, _ = preds
    tree = tmp_path / "A_tree"
    c = load_collection(coll)
    for name in (SEQ2, TEST_SEQ):       # the field's text: frame, grid x, grid y on each sequence's own grid
        rows = a[a["sequence"] == name]
        cells = c.sequence(name).dataset.grid.xy_to_cell(rows[["x", "y"]].to_numpy(), rounding=False)
        (tree / name).parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(tree / f"{name}.txt", np.column_stack([rows["frame"], cells]), fmt="%d %.6f %.6f")
    doc_t, _, _ = run_json(tmp_path, tree, "--root", coll, "--bootstrap", 0, "--no-check")
    doc_c, _, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--bootstrap", 0, "--no-check")
    mt, mc = doc_t["methods"][0], doc_c["methods"][0]
    assert mt["name"] == "A_tree" and mt["counts"] == mc["counts"]
    assert [q["counts"] for q in mt["sequences"]] == [q["counts"] for q in mc["sequences"]]


def test_sequence_names_may_carry_gmvds_prefix(coll, preds, tmp_path):
    d, a, _ = preds
    b = a.drop(columns="score").copy()
    b["sequence"] = "./GMVD_DATA/" + b["sequence"]
    b.to_csv(tmp_path / "pref.csv", index=False)
    doc, _, _ = run_json(tmp_path, tmp_path / "pref.csv", "--root", coll, "--bootstrap", 0)
    ref, _, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--bootstrap", 0)
    assert doc["methods"][0]["counts"] == ref["methods"][0]["counts"]


def test_json_columns_with_a_sequence_list(coll, preds, tmp_path):
    d, a, _ = preds
    cols = {k: a[k].tolist() for k in ("sequence", "frame", "x", "y")}
    (tmp_path / "a.json").write_text(json.dumps({"mvbench_detections": 1, "unit": "m", "columns": cols}))
    doc, _, _ = run_json(tmp_path, tmp_path / "a.json", "--root", coll, "--bootstrap", 0)
    ref, _, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--bootstrap", 0)
    assert doc["methods"][0]["counts"] == ref["methods"][0]["counts"]


# ---- bootstrap ------------------------------------------------------------------------------
def test_two_level_bootstrap_resamples_sequences_as_well_as_frames():
    # sequence 0: every frame perfect (MODA 100); sequence 1: every frame all missed (MODA 0)
    good = np.tile([10, 0, 0, 10, 5.0], (50, 1))
    bad = np.tile([0, 0, 10, 10, 0.0], (50, 1))
    pooled, macro = two_level_bootstrap([[good, bad]], 2000, seed=3)
    lo, hi = np.percentile(macro[0]["MODA"], [2.5, 97.5])
    assert lo == 0 and hi == 100           # a frame bootstrap would stay at 50 exactly
    assert set(np.unique(macro[0]["MODA"])) == {0.0, 50.0, 100.0}
    np.testing.assert_allclose(pooled[0]["MODA"], macro[0]["MODA"])   # equal-sized sequences
    again = two_level_bootstrap([[good, bad]], 2000, seed=3)[1][0]["MODA"]
    np.testing.assert_array_equal(again, macro[0]["MODA"])


def test_two_level_bootstrap_resamples_extra_columns_with_the_same_draws():
    """Extra per-frame columns (the --by-views buckets) are resampled with the metrics' own draws:
    the metrics do not change, and columns equal to the counts give back the pooled totals."""
    from mvbench.evaluation.metrics import clear_mod
    rng = np.random.default_rng(5)
    seqs = [np.column_stack([rng.integers(0, 9, (n, 3)), rng.integers(9, 12, n), rng.random(n)])
            for n in (30, 45, 12)]
    pooled, macro = two_level_bootstrap([seqs], 500, seed=9, block=2)
    p2, m2, tot = two_level_bootstrap([seqs], 500, seed=9, block=2, extra=[a[:, :4] for a in seqs])
    for k in pooled[0]:
        np.testing.assert_array_equal(pooled[0][k], p2[0][k])
        np.testing.assert_array_equal(macro[0][k], m2[0][k])
    assert tot.shape == (500, 4)
    again = clear_mod(tot[:, 0], tot[:, 1], tot[:, 2], tot[:, 3], np.ones(500))
    np.testing.assert_array_equal(again["recall"], pooled[0]["recall"])
    np.testing.assert_array_equal(again["precision"], pooled[0]["precision"])


def test_by_views_on_a_collection_has_bucket_intervals_from_the_two_level_draws(coll, preds, tmp_path):
    d, _, _ = preds
    doc, _, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--bootstrap", 300, "--by-views")
    ref, _, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--bootstrap", 300)
    m, r = doc["methods"][0], ref["methods"][0]
    assert m["ci"] == r["ci"] and m["macro_ci"] == r["macro_ci"]          # the same draws
    seen = [e for e in m["by_views"] if e["n_gt"] > 0]
    assert seen and all(e["recall_ci"][0] <= e["recall_ci"][1] for e in seen)
    assert all(e["recall_ci"] == [None, None] for e in m["by_views"] if e["n_gt"] == 0)
    wide = max(seen, key=lambda e: e["n_gt"])
    assert wide["recall_ci"][0] <= wide["recall"] <= wide["recall_ci"][1]


def test_cis_and_paired_comparisons_on_a_collection(coll, preds, tmp_path):
    d, _, _ = preds
    doc, so, _ = run_json(tmp_path, d / "A.csv", d / "B.csv", "--root", coll, "--bootstrap", 300,
                          "--threshold", "0.5")
    a, b = doc["methods"]
    assert a["name"] == "A"
    for m in (a, b):
        assert m["ci"]["MODA"][0] <= m["metrics"]["MODA"] <= m["ci"]["MODA"][1]
        assert m["macro_ci"]["MODA"][0] <= m["macro"]["MODA"] <= m["macro_ci"]["MODA"][1]
    (c,) = doc["comparisons"]
    assert c["a"] == "A" and c["p_a_better"] > 0.95 and c["p_a_better_macro"] > 0.9
    assert "two-level bootstrap" in so


# ---- scored files ---------------------------------------------------------------------------
def test_scored_file_gets_pooled_ap_and_every_sequence_is_cut_at_one_threshold(coll, preds, tmp_path):
    d, a, _ = preds
    doc, _, _ = run_json(tmp_path, d / "A.csv", "--root", coll, "--bootstrap", 0, "--threshold", "0.55")
    m = doc["methods"][0]
    assert m["threshold"]["value"] == 0.55 and 0 < m["metrics"]["AP"] <= 100 and "mAP" in m["nuscenes"]
    kept = a[a["score"] >= 0.55]
    q = next(q for q in m["sequences"] if q["sequence"] == TEST_SEQ)
    assert q["counts"]["N_pred"] == int((kept["sequence"] == TEST_SEQ).sum())
    assert m["counts"]["N_pred"] == len(kept)
    r = alone(coll, kept.drop(columns="score"), TEST_SEQ)
    assert q["metrics"] == pytest.approx(r.metrics) and q["counts"] == r.counts


def test_threshold_from_validation_uses_the_train_sequences_held_out_frames(coll, tmp_path):
    c = load_collection(coll)
    val_gt = c.ground_truth("train")
    val = noisy(val_gt, 5, keep=1.0, sigma=0.05, fp=5)
    val.to_csv(tmp_path / "val.csv", index=False)
    test = noisy(c.ground_truth("test"), 6)
    test.to_csv(tmp_path / "test.csv", index=False)
    doc, _, _ = run_json(tmp_path, tmp_path / "test.csv", "--root", coll, "--bootstrap", 0,
                         "--threshold-from", tmp_path / "val.csv")
    th = doc["methods"][0]["threshold"]
    assert th["protocol"] == "validation" and th["value"] is not None, th
    # DETECT is the one train sequence with 10 train frames: its last frame (10 %) validates; a
    # validation file without rows there is refused
    assert c.sequence(DETECT).train_frames[-1] == 10
    val[val["sequence"] != DETECT].to_csv(tmp_path / "val2.csv", index=False)
    code, _, se = cli("eval", tmp_path / "test.csv", "--root", coll, "--bootstrap", 0,
                      "--threshold-from", tmp_path / "val2.csv")
    assert code == 2 and "no rows on the train sequences' validation frames" in se


# ---- bad input ------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["unknown", "no_column", "train_only", "empty_name"])
def test_bad_prediction_files_are_one_line_errors(coll, preds, tmp_path, case):
    d, a, _ = preds
    b = a.drop(columns="score").copy()
    if case == "unknown":
        b.loc[5, "sequence"] = "DATASETS/scene9/config1/seq1"
        want = "unknown.csv:7:"          # header + 5 rows before it
    elif case == "no_column":
        b = b.drop(columns="sequence")
        want = "no 'sequence' column"
    elif case == "train_only":
        b.loc[5, "sequence"] = DETECT
        want = "no test frames"
    else:
        b["sequence"] = b["sequence"].astype(object)
        b.loc[3, "sequence"] = ""
        want = "column sequence: missing"
    p = tmp_path / f"{case}.csv"
    b.to_csv(p, index=False)
    code, so, se = cli("eval", p, "--root", coll, "--bootstrap", 0)
    assert code == 2 and str(p) in se and want in se, se
    assert len(se.strip().splitlines()) <= 2


def test_a_mirrored_folder_with_a_file_of_no_sequence_is_refused(coll, tmp_path):
    tree = tmp_path / "tree" / "DATASETS" / "scene7"
    tree.mkdir(parents=True)
    (tree / "seq1.txt").write_text("0 1 1\n")
    code, _, se = cli("eval", tmp_path / "tree", "--root", coll, "--bootstrap", 0)
    assert code == 2 and "unknown sequence" in se and "seq1.txt" in se


def test_one_dataset_options_are_refused_on_a_collection(coll, preds, tmp_path):
    d, _, _ = preds
    for opt in (["--plot", tmp_path / "p.png"], ["--sweep", "0.25:1:0.25"]):
        code, _, se = cli("eval", d / "A_noscore.csv", "--root", coll, *opt)
        assert code == 2 and "not available with a collection" in se
    assert not (tmp_path / "p.png").exists()


def test_a_sequence_column_without_a_collection_is_refused(coll, preds):
    d, _, _ = preds
    code, _, se = cli("eval", d / "A_noscore.csv", "--root", coll / TEST_SEQ)
    assert code == 2 and "'sequence' column" in se and "--root COLLECTION" in se


# ---- a synthetic GMVD-like collection: every sequence its own grid and origin -----------------
@pytest.fixture(scope="module")
def synth_coll(tmp_path_factory):
    pytest.importorskip("cv2")               # the images extra (the minimum-versions CI job has none)
    out = tmp_path_factory.mktemp("gmvd") / "coll"
    code, _, se = cli("synth", out, "--layout", "gmvd", "--scenes", 2, "--frames", 6, "--scale", 0.1, "-q")
    assert code == 0, se
    return out


def test_the_fields_text_on_each_sequences_own_grid_scores_exactly(synth_coll, tmp_path):
    c = load_collection(synth_coll)
    gt = c.ground_truth("test")
    origins = {n: c.sequence(n).dataset.grid.origin for n in gt["sequence"].unique()}
    assert len(set(origins.values())) >= 1 and any(o != (0.0, 0.0) for o in
                                                  (s.dataset.grid.origin for s in c.sequences))
    tree = tmp_path / "tree"
    for name, rows in gt.groupby("sequence"):
        cells = c.sequence(name).dataset.grid.xy_to_cell(rows[["x", "y"]].to_numpy())
        (tree / name).parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(tree / f"{name}.txt", np.column_stack([rows["frame"], cells]), fmt="%d")
    for compat in ("strict", "pyeval"):
        doc, _, _ = run_json(tmp_path, tree, "--root", synth_coll, "--bootstrap", 0, "--compat", compat)
        m = doc["methods"][0]
        assert m["metrics"]["MODA"] == 100.0 and m["macro"]["MODA"] == 100.0, compat
        assert m["counts"]["TP"] == len(gt) and len(m["sequences"]) == gt["sequence"].nunique()


def test_a_folder_of_masks_masks_each_sequence_with_its_own(coll, preds, tmp_path):
    d, a, _ = preds
    masks = tmp_path / "masks"
    for name in (SEQ2, TEST_SEQ):
        (masks / name).parent.mkdir(parents=True, exist_ok=True)
        code, _, se = cli("mask", coll / name, "--method", "margin", "--margin", 2, "--no-preview",
                          "--out", masks / f"{name}.mask.json")
        assert code == 0, se
    doc, so, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--mask", masks, "--bootstrap", 0)
    ref, _, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--bootstrap", 0)
    m, r = doc["methods"][0], ref["methods"][0]
    assert m["counts"]["N_gt"] < r["counts"]["N_gt"]          # GT within 2 m of the border dropped
    for q, qr in zip(m["sequences"], r["sequences"]):
        assert q["counts"]["N_gt"] < qr["counts"]["N_gt"], q["sequence"]
    (masks / f"{SEQ2}.mask.json").unlink()
    code, _, se = cli("eval", d / "A_noscore.csv", "--root", coll, "--mask", masks, "--bootstrap", 0)
    assert code == 2 and f"no mask for sequence {SEQ2}" in se


# ---- camera counts on a collection (issue: camera protocols, item 5) ---------------------------
def test_gt_visible_in_and_by_views_per_sequence_then_pooled(coll, preds, tmp_path):
    d, _, _ = preds
    c = load_collection(coll)
    expect = {n: c.sequence(n).dataset.view_counts(c.sequence(n).test_frames) for n in (SEQ2, TEST_SEQ)}
    doc, _, _ = run_json(tmp_path, d / "A_noscore.csv", "--root", coll, "--bootstrap", 0,
                         "--gt-visible-in", 4, "--by-views")
    m = doc["methods"][0]
    for q in m["sequences"]:
        assert q["counts"]["N_gt"] == int((expect[q["sequence"]] >= 4).sum()), q["sequence"]
    assert doc["gt"]["n_ignored"] == sum(int((v < 4).sum()) for v in expect.values()) > 0
    bv = m["by_views"]
    assert len(bv) == 8                         # 0..7: the larger rig's cameras
    assert sum(e["n_gt"] for e in bv) == sum(v.size for v in expect.values())
    assert sum(e["n_gt"] for e in bv if not e["ignored"]) == m["counts"]["N_gt"]


def test_camera_numbers_are_refused_across_different_rigs_and_names_must_exist_in_each(coll, preds):
    d, _, _ = preds
    code, _, se = cli("eval", d / "A_noscore.csv", "--root", coll, "--cameras", "1,2", "--by-views")
    assert code == 2 and "different rigs" in se and "names" in se
    code, _, se = cli("eval", d / "A_noscore.csv", "--root", coll, "--cameras", "CVLab1", "--by-views")
    assert code == 2 and "no camera named 'CVLab1'" in se and SEQ2 in se


def test_the_released_default_mask_is_refused_on_sequences_with_grids_of_their_own(synth_coll, tmp_path):
    gt = load_collection(synth_coll).ground_truth("test")
    gt[["sequence", "frame", "x", "y"]].to_csv(tmp_path / "p.csv", index=False)
    code, _, se = cli("eval", tmp_path / "p.csv", "--root", synth_coll, "--mask", "--bootstrap", 0)
    assert code == 2 and "grid of its own" in se
    code, _, se = cli("eval", tmp_path / "p.csv", "--root", synth_coll, "--bootstrap", 0)
    assert code == 0, se


def test_scores_are_not_used_with_ignored_people_on_a_collection_either(coll, preds, tmp_path):
    d, _, _ = preds
    doc, _, _ = run_json(tmp_path, d / "A.csv", "--root", coll, "--bootstrap", 0, "--gt-visible-in", 4)
    m = doc["methods"][0]
    assert "AP" not in m["metrics"] and any("know no ignored people" in n for n in m["notes"])
    code, _, se = cli("eval", d / "A.csv", "--root", coll, "--bootstrap", 0, "--gt-visible-in", 4, "--threshold", 0.5)
    assert code == 2 and "know no ignored people" in se


# ---- the first prediction file read while the sequences are read ------------------------------
def test_a_file_read_ahead_scores_as_read_in_turn_and_errors_keep_their_order(tmp_path, monkeypatch):
    """On a collection read by forked processes the first prediction file is read meanwhile:
    the JSON is the one of reading it in turn; a bad file's error is the same; and when the
    ground truth is bad too, the ground truth's error comes first, as before."""
    from gmvdsets import many_sequences
    from mvbench.datasets import collection as C
    from mvbench.evaluation import collection as E

    root, seqs = many_sequences(tmp_path, 10)                    # 8 test sequences
    assert len(load_collection(root).split_frames("test")) >= C.PARALLEL_FROM
    gt = load_collection(root).ground_truth("test")
    pred = tmp_path / "p.csv"
    noisy(gt, 3).to_csv(pred, index=False)
    read, real = [], E.read_ahead
    monkeypatch.setattr(E, "read_ahead", lambda *a: read.append(a[0]) or real(*a))
    ahead, _, _ = run_json(tmp_path, pred, "--root", root, "--bootstrap", "50")
    assert read == [pred]
    monkeypatch.setattr(C, "PARALLEL_FROM", 10 ** 6)                 # one process: nothing read ahead
    in_turn, _, _ = run_json(tmp_path, pred, "--root", root, "--bootstrap", "50")
    assert read == [pred]
    for doc in (ahead, in_turn):
        doc.pop("command", None)
        doc["settings"].pop("command", None)
    assert ahead["methods"] == in_turn["methods"]
    monkeypatch.undo()
    bad = tmp_path / "bad.csv"
    bad.write_text(pred.read_text().replace(seqs[4], "DATASETS/scene9/config9/seq9", 1))
    errors = []
    for parallel in (C.PARALLEL_FROM, 10 ** 6):
        monkeypatch.setattr(C, "PARALLEL_FROM", parallel)
        code, _, err = cli("eval", bad, "--root", root)
        errors.append((code, err))
        (root / seqs[5] / "annotations_positions" / "00003.json").write_text('[{"personID": 1}]')
        code, _, err = cli("eval", bad, "--root", root)
        errors.append((code, err))
        (root / seqs[5] / "annotations_positions" / "00003.json").write_bytes(
            need_data("multiviewx", "annotations_positions", "00003.json").read_bytes())
    assert errors[0] == errors[2] and errors[1] == errors[3]
    assert errors[0][0] == 2 and "unknown sequence" in errors[0][1] and "bad.csv" in errors[0][1]
    assert errors[1][0] == 2 and "positionID" in errors[1][1] and seqs[5] in errors[1][1]


def test_sequences_scored_by_forked_processes_give_the_document_of_one_process(tmp_path, monkeypatch):
    """A large collection's sequences are scored by forked processes taking them in turn: the
    JSON and the warnings (their order included) are those of scoring them in one process."""
    import os

    from gmvdsets import many_sequences
    from mvbench.datasets import forked as F
    from mvbench.evaluation import collection_run as R
    from mvbench.evaluation import run as RUN

    root, _ = many_sequences(tmp_path, 10)
    gt = load_collection(root).ground_truth("test")
    names = list(gt["sequence"].unique())
    p = noisy(gt, 4)
    p = p[p["sequence"] != names[2]]                              # a sequence without predictions: a warning
    p.loc[p["sequence"] == names[5], "x"] += 4.0                  # partly off the area: another warning
    pred = tmp_path / "p.csv"
    p.to_csv(pred, index=False)
    monkeypatch.setattr(F, "_processors", lambda: 2)
    real = RUN.score_table

    def score_table(*a, **k):                                     # who scored: a file per process
        (tmp_path / f"scored-by-{os.getpid()}").touch()
        return real(*a, **k)
    monkeypatch.setattr(RUN, "score_table", score_table)
    docs = []
    for points in (0, 10 ** 12):
        monkeypatch.setattr(R, "PARALLEL_POINTS", points)
        doc, so, se = run_json(tmp_path, pred, "--root", root, "--bootstrap", "30")
        doc.pop("command", None)
        docs.append((doc["methods"], so, se))
        if points == 0:
            scorers = {int(f.name.split("-")[-1]) for f in tmp_path.glob("scored-by-*")}
            assert scorers - {os.getpid()}                        # forked processes scored
    assert docs[0] == docs[1]
    notes = json.dumps(docs[0][0])
    assert "no predictions for sequence" in notes and "outside" in notes and "outside" in docs[0][2]
