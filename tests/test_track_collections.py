"""`mvbench eval TRACKS --track --root COLLECTION`: each sequence scored as it is alone, pooled as
TrackEval's combine_sequences pools sequences (checked against TrackEval itself), the mean over
sequences, track files with a sequence column or a folder mirroring the tree, the two-level
bootstrap, and bad input as one-line errors."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from gmvdsets import cli
from oracles import oracle
from test_collections import DETECT, SEQ1, SEQ2, TEST_SEQ, build
from mvbench.datasets.collection import load_collection
from mvbench.datasets.kinds import get_kind
from mvbench.evaluation.matching.strict import RADIUS_TOL
from mvbench.tracking.collection_stats import resample
from mvbench.tracking.gt import split_jumps
from mvbench.tracking.metrics import METRIC_KEYS, combine_sequences, score_tracks
from mvbench.tracking.statistics import SHIFTED_KEYS, prepare_method

TOL = 1e-9
#: three test sequences (two MultiviewX copies with the same ids, frames 1..10; a Wildtrack copy,
#: 100 frames) and a train-only one
TRAIN = f"train,GMVD_DATA/{DETECT},1,0\n"
TEST = f"test,./GMVD_DATA/{SEQ1},0,0\ntest,{SEQ2},0,0\ntest,./GMVD_DATA/{TEST_SEQ},0,100\n"
SCORED = [SEQ1, SEQ2, TEST_SEQ]


@pytest.fixture(scope="module")
def coll(tmp_path_factory):
    return build(tmp_path_factory.mktemp("tcoll"), train=TRAIN, test=TEST)


@pytest.fixture(scope="module")
def alone(coll):
    """Each scored sequence's GT tracks as that sequence alone gives them: its annotations on its
    frames of the split, ids split at jumps at its kind's rate; and those frames."""
    c = load_collection(coll)
    out = {}
    for name, frames in c.split_frames("test").items():
        ds = c.sequence(name).dataset
        g, _ = split_jumps(ds.ground_truth(frames)[["frame", "id", "x", "y"]], get_kind(ds.kind).frame_rate)
        out[name] = (g, np.asarray(frames, np.int64))
    return out


def perturb(gt: pd.DataFrame, seed: int, sigma: float, cut: float, swaps: int, fps: int) -> pd.DataFrame:
    """Tracks from GT tracks: position noise, tracks that start late or end early (missed rows),
    identity swaps from a frame on, a track continued under a new id and short false tracks."""
    rng = np.random.default_rng(seed)
    t = gt.copy()
    t["x"] += rng.normal(0, sigma, len(t))
    t["y"] += rng.normal(0, sigma, len(t))
    ids, frames = np.unique(t["id"]), np.unique(t["frame"])
    first = t.groupby("id")["frame"].transform("min").to_numpy()
    last = t.groupby("id")["frame"].transform("max").to_numpy()
    span = np.maximum(last - first, 1)
    head = dict(zip(ids, rng.random(ids.size) < 0.5))
    lose = np.array([head[i] for i in t["id"]])
    f = t["frame"].to_numpy()
    t = t[np.where(lose, f >= first + cut * span, f <= last - cut * span)]
    for _ in range(swaps):
        a, b = rng.choice(ids, 2, replace=False)
        late = t["frame"] >= rng.choice(frames[len(frames) // 3:])
        ia, ib = late & (t["id"] == a), late & (t["id"] == b)
        t.loc[ia, "id"], t.loc[ib, "id"] = b, a
    one = rng.choice(ids)
    t.loc[(t["id"] == one) & (t["frame"] >= np.median(frames)), "id"] = 5000
    fp = pd.DataFrame({"frame": rng.choice(frames, fps), "id": 6000 + np.arange(fps),
                       "x": rng.uniform(t["x"].min(), t["x"].max(), fps),
                       "y": rng.uniform(t["y"].min(), t["y"].max(), fps)})
    return pd.concat([t, fp], ignore_index=True).sort_values(["frame", "id"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def tracks(alone, tmp_path_factory):
    """Methods A (mild errors) and B (more) as files with a sequence column: {name: (path, {seq: table})}."""
    d = tmp_path_factory.mktemp("tracks")
    out = {}
    for name, (sigma, cut, swaps, fps) in {"A": (0.08, 0.05, 1, 3), "B": (0.2, 0.25, 4, 12)}.items():
        per = {s: perturb(alone[s][0], 11 * k + (name == "B"), sigma, cut, swaps, fps)
               for k, s in enumerate(SCORED)}
        rows = pd.concat([t.assign(sequence=s) for s, t in per.items()], ignore_index=True)
        rows[["sequence", "frame", "id", "x", "y"]].to_csv(d / f"{name}.csv", index=False)
        out[name] = (d / f"{name}.csv", per)
    return out


def run_json(tmp_path, *args):
    out = tmp_path / "r.json"
    code, so, se = cli("eval", *args, "--track", "--json", out, "--force")
    assert code == 0, se
    return json.loads(out.read_text()), so, se


def same(a, b, tol=TOL):
    if b is None or (isinstance(b, float) and not np.isfinite(b)):
        return a is None
    return a is not None and abs(a - b) <= tol


@pytest.fixture(scope="module")
def doc(coll, tracks, tmp_path_factory):
    return run_json(tmp_path_factory.mktemp("run"), tracks["A"][0], tracks["B"][0], "--root", coll,
                    "--bootstrap", 0)[0]


# ---- each sequence alone --------------------------------------------------------------------
def test_each_sequence_scores_exactly_as_that_sequence_alone(doc, alone, tracks):
    g1, g2 = alone[SEQ1][0], alone[SEQ2][0]
    assert set(g1["id"]) & set(g2["id"])                  # the copies share ids: ids are per sequence
    for m in doc["methods"]:
        assert [q["sequence"] for q in m["sequences"]] == SCORED
        for q in m["sequences"]:
            gt, frames = alone[q["sequence"]]
            ref = score_tracks(gt, tracks[m["name"]][1][q["sequence"]], 1.0, frames)
            assert q["frames"] == frames.size
            for k in METRIC_KEYS:
                assert same(q["metrics"][k], ref.metrics[k]), (m["name"], q["sequence"], k)
            assert q["counts"] == ref.counts
    b = next(m for m in doc["methods"] if m["name"] == "B")
    assert sum(q["metrics"]["IDSW"] for q in b["sequences"]) > 0          # the swaps are there to be pooled


# ---- pooled = TrackEval's combine_sequences --------------------------------------------------
def _dist(g, p):
    return np.hypot(g["x"].to_numpy()[:, None] - p["x"].to_numpy()[None, :],
                    g["y"].to_numpy()[:, None] - p["y"].to_numpy()[None, :])


def trackeval_data(gt, pred, frames, similarity):
    """TrackEval's per-sequence data dict: ids renumbered 0.., one entry per scored frame."""
    pred = pred[pred["frame"].isin(frames)]
    gids = {v: i for i, v in enumerate(np.unique(gt["id"]))}
    pids = {v: i for i, v in enumerate(np.unique(pred["id"]))}
    data = {"num_gt_dets": len(gt), "num_tracker_dets": len(pred), "num_gt_ids": len(gids),
            "num_tracker_ids": len(pids), "num_timesteps": len(frames), "gt_ids": [], "tracker_ids": [],
            "similarity_scores": []}
    for f in frames:
        g, p = gt[gt["frame"] == f].sort_values("id"), pred[pred["frame"] == f].sort_values("id")
        data["gt_ids"].append(np.array([gids[v] for v in g["id"]], dtype=int))
        data["tracker_ids"].append(np.array([pids[v] for v in p["id"]], dtype=int))
        data["similarity_scores"].append(similarity(_dist(g, p)))
    return data


def trackeval_combined(alone, per):
    """TrackEval's HOTA, CLEAR and Identity on each sequence, then their combine_sequences."""
    te = oracle("trackeval.metrics")
    hota, clear = te.HOTA({"PRINT_CONFIG": False}), te.CLEAR({"THRESHOLD": 0.5, "PRINT_CONFIG": False})
    ident = te.Identity({"THRESHOLD": 0.5, "PRINT_CONFIG": False})
    res = {"HOTA": {}, "CLEAR": {}, "Identity": {}}
    for s in SCORED:
        gt, frames = alone[s]
        # HOTA: s = max(0, 1 - d / r); CLEAR / identity: a match is d <= r, i.e. 1 - d / 2r >= 0.5
        res["HOTA"][s] = hota.eval_sequence(trackeval_data(gt, per[s], frames, lambda d: np.maximum(0, 1 - d)))
        gated = lambda d: np.maximum(0, 1 - d / (2 * (1.0 + RADIUS_TOL)))         # noqa: E731
        res["CLEAR"][s] = clear.eval_sequence(trackeval_data(gt, per[s], frames, gated))
        res["Identity"][s] = ident.eval_sequence(trackeval_data(gt, per[s], frames, gated))
    return ({s: r for s, r in res["CLEAR"].items()},
            {"HOTA": hota.combine_sequences(res["HOTA"]), "CLEAR": clear.combine_sequences(res["CLEAR"]),
             "Identity": ident.combine_sequences(res["Identity"])})


def test_pooled_metrics_equal_trackevals_combined_sequences(doc, alone, tracks):
    for m in doc["methods"]:
        per_seq, comb = trackeval_combined(alone, tracks[m["name"]][1])
        for q in m["sequences"]:                  # the oracle agrees with each sequence first
            assert same(q["metrics"]["MOTA"], 100 * per_seq[q["sequence"]]["MOTA"]), q["sequence"]
        ref = {**{k: 100 * float(np.mean(comb["HOTA"][k])) for k in ("HOTA", "DetA", "AssA", "LocA")},
               **{k: 100 * float(comb["Identity"][k]) for k in ("IDF1", "IDP", "IDR")},
               "MOTA": 100 * float(comb["CLEAR"]["MOTA"]), "IDSW": int(comb["CLEAR"]["IDSW"])}
        # (Frag is py-motmetrics' count, not TrackEval's: it pools by summing, test_counts_pool_by_summing)
        for k, v in ref.items():
            assert same(m["metrics"][k], v), (m["name"], k, m["metrics"][k], v)
        assert m["counts"]["IDTP"] == int(comb["Identity"]["IDTP"])
        # pooling is not averaging: the sequences differ in size, and the figures do too
        assert abs(m["metrics"]["HOTA"] - m["macro"]["HOTA"]) > 1e-6
        assert abs(m["metrics"]["IDF1"] - m["macro"]["IDF1"]) > 1e-6


def test_combine_sequences_of_one_sequence_is_that_sequence(alone, tracks):
    gt, frames = alone[TEST_SEQ]
    s = score_tracks(gt, tracks["B"][1][TEST_SEQ], 1.0, frames)
    c = combine_sequences([s], 1.0)
    for k in METRIC_KEYS:
        assert c.metrics[k] == pytest.approx(s.metrics[k], abs=1e-12), k


def test_macro_is_the_mean_over_sequences_of_each_metric(doc):
    for m in doc["methods"]:
        for k in METRIC_KEYS:
            vals = [q["metrics"][k] for q in m["sequences"]]
            assert same(m["macro"][k], float(np.mean(vals)), 1e-12), k


def test_counts_pool_by_summing(doc):
    for m in doc["methods"]:
        for k in ("num_objects", "num_switches", "num_false_positives", "num_fragmentations", "IDTP", "IDFN",
                  "mostly_tracked", "frames"):
            assert m["counts"][k] == sum(q["counts"][k] for q in m["sequences"]), k
        assert m["frames"] == sum(q["frames"] for q in m["sequences"]) == 120


# ---- inputs ----------------------------------------------------------------------------------
def test_a_folder_mirroring_the_tree_scores_as_the_sequence_column(coll, tracks, doc, tmp_path):
    per = tracks["A"][1]
    d = tmp_path / "A"
    (d / "DATASETS/scene1/config1").mkdir(parents=True)
    per[SEQ1].to_csv(d / f"{SEQ1}.csv", index=False)                        # DIR/<sequence>.csv
    (d / SEQ2).mkdir()                                                       # one file in DIR/<sequence>/
    (d / SEQ2 / "tracks.json").write_text(json.dumps(
        {"mvbench_tracks": 1, "tracks": [{"frame": int(f), "id": int(i), "x": x, "y": y} for f, i, x, y in
                                         per[SEQ2][["frame", "id", "x", "y"]].itertuples(index=False)]}))
    (d / "DATASETS/scene5/config1").mkdir(parents=True)
    per[TEST_SEQ].assign(sequence="./GMVD_DATA/" + TEST_SEQ)[["sequence", "frame", "id", "x", "y"]].to_csv(
        d / f"{TEST_SEQ}.csv", index=False)                                  # its own sequence column agrees
    got, _, _ = run_json(tmp_path, d, "--root", coll, "--bootstrap", 0)
    want = next(m for m in doc["methods"] if m["name"] == "A")
    m = got["methods"][0]
    assert m["name"] == "A"
    for key in ("metrics", "counts", "macro", "sequences"):
        assert m[key] == want[key], key


def test_a_json_file_with_sequence_fields_and_gmvd_spellings_scores_the_same(coll, tracks, doc, tmp_path):
    recs = [{"sequence": ("./GMVD_DATA/" if k % 2 else "") + s, "frame": int(f), "id": int(i), "x": x, "y": y}
            for k, s in enumerate(SCORED)
            for f, i, x, y in tracks["B"][1][s][["frame", "id", "x", "y"]].itertuples(index=False)]
    (tmp_path / "B.json").write_text(json.dumps({"mvbench_tracks": 1, "tracks": recs}))
    got, _, _ = run_json(tmp_path, tmp_path / "B.json", "--root", coll, "--bootstrap", 0)
    want = next(m for m in doc["methods"] if m["name"] == "B")
    assert got["methods"][0]["metrics"] == want["metrics"]
    assert got["methods"][0]["sequences"] == want["sequences"]


def test_a_sequence_without_tracks_counts_its_gt_as_missed(coll, tracks, tmp_path):
    rows = pd.read_csv(tracks["A"][0])
    rows[rows["sequence"] != SEQ2].to_csv(tmp_path / "part.csv", index=False)
    got, _, _ = run_json(tmp_path, tmp_path / "part.csv", "--root", coll, "--bootstrap", 0)
    m = got["methods"][0]
    q = next(q for q in m["sequences"] if q["sequence"] == SEQ2)
    assert q["counts"]["num_misses"] == q["counts"]["num_objects"] > 0 and q["metrics"]["MOTA"] == 0.0
    assert any(f"no tracks for sequence {SEQ2}" in n for n in m["notes"])


# ---- terminal, CSV, per-frame ----------------------------------------------------------------
def test_the_terminal_shows_pooled_and_mean_rows_and_per_sequence_rows_on_request(coll, tracks):
    code, so, se = cli("eval", tracks["A"][0], "--root", coll, "--track", "--bootstrap", 0)
    assert code == 0, se
    assert "A (pooled)" in so and "A (mean of 3 sequences)" in so and f"A {TEST_SEQ}" not in so
    code, so, se = cli("eval", tracks["A"][0], "--root", coll, "--track", "--bootstrap", 0, "--per-sequence")
    assert code == 0, se
    lines = so.splitlines()
    assert all(any(ln.startswith(f"A {s} ") for ln in lines) for s in SCORED)
    assert lines.index(next(ln for ln in lines if ln.startswith("A (pooled)"))) < \
        lines.index(next(ln for ln in lines if ln.startswith(f"A {SEQ1}")))


def test_csv_and_per_frame_name_the_sequences(coll, tracks, tmp_path):
    code, _, se = cli("eval", tracks["A"][0], "--root", coll, "--track", "--bootstrap", 0,
                      "--csv", tmp_path / "r.csv", "--per-frame", tmp_path / "pf.csv", "-q")
    assert code == 0, se
    c = pd.read_csv(tmp_path / "r.csv")
    assert c["sequence"].tolist() == ["pooled", "mean", *SCORED]
    pf = pd.read_csv(tmp_path / "pf.csv")
    assert pf.groupby("sequence").size().to_dict() == {SEQ1: 10, SEQ2: 10, TEST_SEQ: 100}
    pooled = c[c["sequence"] == "pooled"].iloc[0]
    assert pooled["MOTA"] == pytest.approx(100 * (1 - (pf["misses"].sum() + pf["switches"].sum()
                                                       + pf["false_positives"].sum()) / pf["gt"].sum()))


# ---- the two-level bootstrap -----------------------------------------------------------------
def repeated(t: pd.DataFrame, frames: np.ndarray, w: np.ndarray) -> pd.DataFrame:
    """The rows of frame ``frames[k]`` ``w[k]`` times, each copy a frame of its own."""
    parts = []
    for k, f in enumerate(frames.tolist()):
        rows = t[t["frame"] == f]
        parts += [rows.assign(frame=10 * k + r) for r in range(int(w[k]))]
    return pd.concat(parts, ignore_index=True) if parts else t.iloc[:0]


def test_a_resample_is_the_pooled_score_of_its_drawn_sequence_copies(alone, tracks):
    """Sequence 0 drawn twice (two copies, own frame draws), sequence 2 once, 1 not at all:
    IDF1/HOTA... equal combine_sequences of the copies built by repeating frames; the summed
    metrics equal the weighted per-frame events; macro is the mean over the three copies."""
    rng = np.random.default_rng(3)
    preps = [prepare_method(alone[s][0], tracks["B"][1][s], 1.0, alone[s][1]) for s in SCORED]
    draws = np.array([[0, 2, 0]])
    w = [rng.integers(0, 3, (2, 10)), np.zeros((0, 10)), rng.integers(0, 3, (1, 100))]
    pooled, macro = resample(preps, draws, [x.astype(float) for x in w])
    copies = [(0, w[0][0]), (2, w[2][0]), (0, w[0][1])]
    scores = []
    for s, wk in copies:
        gt, frames = alone[SCORED[s]]
        scores.append(score_tracks(repeated(gt, frames, wk), repeated(tracks["B"][1][SCORED[s]], frames, wk), 1.0,
                                   np.arange(10 * frames.size)))
    ref = combine_sequences(scores, 1.0).metrics
    for k in (*SHIFTED_KEYS, "MODA", "MODP"):
        assert pooled[k][0] == pytest.approx(ref[k], abs=TOL), k
        assert macro[k][0] == pytest.approx(np.mean([sc.metrics[k] for sc in scores]), abs=TOL), k
    err = sum(wk @ (preps[s].table["misses"] + preps[s].table["switches"] + preps[s].table["false_positives"])
              for s, wk in copies)
    n_gt = sum(wk @ preps[s].table["gt"] for s, wk in copies)
    assert pooled["MOTA"][0] == pytest.approx(100 * (1 - err / n_gt), abs=TOL)


def test_bootstrap_gives_pooled_and_mean_intervals_and_paired_comparisons(coll, tracks, tmp_path):
    args = (tracks["A"][0], tracks["B"][0], "--root", coll, "--bootstrap", 40, "--seed", 5)
    d1, so, _ = run_json(tmp_path, *args)
    d2, _, _ = run_json(tmp_path, *args)
    assert d1["methods"] == d2["methods"]                                   # seeded
    s = d1["settings"]
    assert s["bootstrap"] == 40 and s["levels"].startswith("sequences, then frames") and s["circular"] is True
    for m in d1["methods"]:
        for key, point in (("ci", m["metrics"]), ("macro_ci", m["macro"])):
            lo, hi = m[key]["MOTA"]
            assert lo <= point["MOTA"] <= hi and lo < hi, (m["name"], key)
            assert set(m[key]) >= {"MOTA", "IDF1", "HOTA", "DetA", "AssA"}
    (c,) = d1["comparisons"]
    assert (c["a"], c["b"]) == ("A", "B")
    assert c["p_a_better"]["HOTA"] > 0.9 and c["p_a_better_macro"]["IDF1"] > 0.9
    assert "CIs: two-level bootstrap (sequences, then circular-block frames), 40 resamples" in so


# ---- bad input -------------------------------------------------------------------------------
def _fails(*args):
    code, so, se = cli("eval", *args)
    assert code == 2, (so, se)
    lines = se.strip().splitlines()                  # warnings (the GT's id jumps), then one error line
    assert lines and lines[-1].startswith("mvbench: error: "), se
    assert all(ln.startswith("mvbench: warning: ") for ln in lines[:-1]), se
    return lines[-1]


def test_an_unknown_sequence_names_the_file_and_its_line(coll, tracks, tmp_path):
    rows = pd.read_csv(tracks["A"][0])
    rows.loc[7, "sequence"] = "DATASETS/scene9/config1/seq1"
    rows.to_csv(tmp_path / "bad.csv", index=False)
    msg = _fails(tmp_path / "bad.csv", "--root", coll, "--track")
    assert "bad.csv:9" in msg and "unknown sequence 'DATASETS/scene9/config1/seq1'" in msg


def test_a_file_without_a_sequence_column_is_refused(coll, tracks, tmp_path):
    tracks["A"][1][SEQ1].to_csv(tmp_path / "plain.csv", index=False)
    assert "no 'sequence' column" in _fails(tmp_path / "plain.csv", "--root", coll, "--track")


def test_a_sequence_column_without_a_collection_is_refused(coll, tracks):
    msg = _fails(tracks["A"][0], "--root", coll / SEQ1, "--track")
    assert "'sequence' column" in msg and "--root COLLECTION" in msg


def test_a_sequence_outside_the_split_is_an_error_unless_extra_frames_are_allowed(coll, alone, tracks, tmp_path):
    rows = pd.read_csv(tracks["A"][0])
    extra = rows[rows["sequence"] == SEQ1].assign(sequence=DETECT)          # a train-only sequence
    pd.concat([rows, extra]).to_csv(tmp_path / "extra.csv", index=False)
    msg = _fails(tmp_path / "extra.csv", "--root", coll, "--track")
    assert f"sequence {DETECT}, which has no test frames" in msg and "--allow-extra-frames" in msg
    got, _, _ = run_json(tmp_path, tmp_path / "extra.csv", "--root", coll, "--bootstrap", 0, "--allow-extra-frames")
    m = got["methods"][0]
    assert [q["sequence"] for q in m["sequences"]] == SCORED
    assert any(DETECT in n and "dropped" in n for n in m["notes"])


def test_the_same_id_twice_in_a_frame_of_one_sequence_names_its_line(coll, tracks, tmp_path):
    rows = pd.read_csv(tracks["A"][0])
    dup = rows[rows["sequence"] == SEQ2].iloc[[0]]
    pd.concat([rows, dup]).to_csv(tmp_path / "dup.csv", index=False)
    msg = _fails(tmp_path / "dup.csv", "--root", coll, "--track")
    assert f"dup.csv:{len(rows) + 2}" in msg and "twice" in msg


@pytest.mark.parametrize("extra, words", [(("--plot", "p.png"), "--plot is not available with a collection"),
                                          (("--compat", "motmetrics"), "not with a collection"),
                                          (("--gt", "gt.csv"), "--gt is not available with a collection")])
def test_options_for_one_dataset_are_refused_on_a_collection(coll, tracks, tmp_path, extra, words):
    extra = tuple(str(tmp_path / e) if e.endswith((".png", ".csv")) else e for e in extra)
    if "--gt" in extra:
        tracks["A"][1][SEQ1].to_csv(extra[-1], index=False)
    assert words in _fails(tracks["A"][0], "--root", coll, "--track", *extra)
