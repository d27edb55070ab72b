"""Tracking metrics equal the field's libraries: py-motmetrics (CLEAR MOT, identity) and
TrackEval's HOTA class, to 1e-9, on real Wildtrack tracks with perturbations and on seeded
random scenes. The oracles run here only; mvbench never imports them."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from oracles import oracle  # noqa: E402

mm = oracle("motmetrics")          # in the `test` extra; fails when missing (skips only with MVBENCH_NO_ORACLES=1)


def _trackeval_hota():
    """TrackEval's HOTA class; not an extra (its opencv-python requirement would replace the
    headless build), so CI installs it with `pip install --no-deps trackeval` and a missing one
    fails here instead of skipping silently."""
    return oracle("trackeval.metrics.hota")

from mvbench.evaluation.matching.strict import RADIUS_TOL  # noqa: E402
from mvbench.tracking.metrics import METRIC_KEYS, score_tracks, track_metrics  # noqa: E402

TOL = 1e-9


# ---------------------------------------------------------------------------------------------
# the oracles, fed frame by frame in mvbench's row order (frame, then id)
# ---------------------------------------------------------------------------------------------
def _frames(gt, pred):
    return np.union1d(gt["frame"].to_numpy(), pred["frame"].to_numpy())


def _dist(g, p):
    dx = g["x"].to_numpy()[:, None] - p["x"].to_numpy()[None, :]
    dy = g["y"].to_numpy()[:, None] - p["y"].to_numpy()[None, :]
    return np.sqrt(dx * dx + dy * dy)


def _per_frame(gt, pred):
    gt = gt.sort_values(["frame", "id"])
    pred = pred.sort_values(["frame", "id"])
    gg, pg = dict(list(gt.groupby("frame"))), dict(list(pred.groupby("frame")))
    empty = gt.iloc[:0]
    for f in _frames(gt, pred):
        yield f, gg.get(f, empty), pg.get(f, pred.iloc[:0])


def oracle_motmetrics(gt, pred, radius):
    acc = mm.MOTAccumulator()
    for f, g, p in _per_frame(gt, pred):
        d = _dist(g, p)
        d[d > radius + RADIUS_TOL] = np.nan
        acc.update(g["id"].tolist(), p["id"].tolist(), d, frameid=int(f))
    names = ["mota", "motp", "idf1", "idp", "idr", "num_switches", "num_fragmentations",
             "mostly_tracked", "partially_tracked", "mostly_lost", "precision", "recall"]
    s = mm.metrics.create().compute(acc, metrics=names, name="x").iloc[0]
    return {"MOTA": 100 * s["mota"], "MOTP_m": s["motp"], "IDF1": 100 * s["idf1"], "IDP": 100 * s["idp"],
            "IDR": 100 * s["idr"], "IDSW": s["num_switches"], "Frag": s["num_fragmentations"],
            "MT": s["mostly_tracked"], "PT": s["partially_tracked"], "ML": s["mostly_lost"],
            "precision": 100 * s["precision"], "recall": 100 * s["recall"]}


def oracle_hota(gt, pred, radius):
    gids = {v: i for i, v in enumerate(np.unique(gt["id"]))}
    pids = {v: i for i, v in enumerate(np.unique(pred["id"]))}
    data = {"num_gt_dets": len(gt), "num_tracker_dets": len(pred), "num_gt_ids": len(gids),
            "num_tracker_ids": len(pids), "gt_ids": [], "tracker_ids": [], "similarity_scores": []}
    for _, g, p in _per_frame(gt, pred):
        data["gt_ids"].append(np.array([gids[v] for v in g["id"]], dtype=int))
        data["tracker_ids"].append(np.array([pids[v] for v in p["id"]], dtype=int))
        data["similarity_scores"].append(np.maximum(0.0, 1.0 - _dist(g, p) / radius))
    res = _trackeval_hota().HOTA().eval_sequence(data)
    return {k: 100 * float(np.mean(res[k])) for k in ("HOTA", "DetA", "AssA", "LocA")}


def assert_same(gt, pred, radius=1.0):
    ours = track_metrics(gt, pred, radius)
    ref = {**oracle_motmetrics(gt, pred, radius), **oracle_hota(gt, pred, radius)}
    for k, v in ref.items():
        a = ours[k]
        if np.isnan(v):
            assert np.isnan(a), (k, a, v)
        else:
            assert abs(a - v) <= TOL, (k, a, v)
    return ours


# ---------------------------------------------------------------------------------------------
# perturbations of real GT tracks
# ---------------------------------------------------------------------------------------------
def noisy(gt, rng, sigma):
    out = gt.copy()
    out["x"] = out["x"] + rng.normal(0, sigma, len(out))
    out["y"] = out["y"] + rng.normal(0, sigma, len(out))
    return out


def drop(df, rng, frac):
    return df[rng.random(len(df)) >= frac].reset_index(drop=True)


def add_fps(df, rng, n, first_id=100000):
    frames = rng.choice(np.unique(df["frame"]), n)
    fp = pd.DataFrame({"frame": frames, "id": first_id + np.arange(n),
                       "x": rng.uniform(df["x"].min(), df["x"].max(), n),
                       "y": rng.uniform(df["y"].min(), df["y"].max(), n)})
    return pd.concat([df, fp], ignore_index=True)


def swap_ids(df, rng, n_swaps):
    """From a random frame on, two tracks exchange their ids."""
    out = df.copy()
    ids = np.unique(out["id"])
    for _ in range(n_swaps):
        a, b = rng.choice(ids, 2, replace=False)
        f0 = rng.choice(np.unique(out["frame"]))
        late = out["frame"] >= f0
        ia, ib = late & (out["id"] == a), late & (out["id"] == b)
        out.loc[ia, "id"], out.loc[ib, "id"] = b, a
    return out


def fragment(df, rng, n):
    """A track loses a run of frames and comes back under a new id."""
    out = df.copy()
    for k in range(n):
        i = rng.choice(np.unique(out["id"]))
        fr = np.sort(out.loc[out["id"] == i, "frame"].to_numpy())
        if fr.size < 6:
            continue
        a = rng.integers(1, fr.size - 4)
        gap = (out["id"] == i) & (out["frame"] >= fr[a]) & (out["frame"] < fr[a + 2])
        out = out[~gap]
        out.loc[(out["id"] == i) & (out["frame"] >= fr[a + 2]), "id"] = 200000 + k
    return out.reset_index(drop=True)


@pytest.fixture(scope="module")
def wt_test(wildtrack):
    return wildtrack.ground_truth("test")


def test_perfect_tracks_score_100(wt_test):
    m = assert_same(wt_test, wt_test)
    assert m["MOTA"] == 100 and m["IDF1"] == 100 and m["IDSW"] == 0 and abs(m["HOTA"] - 100) < 1e-9


@pytest.mark.parametrize("sigma", [0.05, 0.2, 0.4])
def test_noise_matches_oracles(wt_test, sigma):
    rng = np.random.default_rng(1)
    assert_same(wt_test, noisy(wt_test, rng, sigma))


def test_misses_and_false_positives_match_oracles(wt_test):
    rng = np.random.default_rng(2)
    assert_same(wt_test, add_fps(drop(noisy(wt_test, rng, 0.15), rng, 0.2), rng, 300))


def test_identity_swaps_match_oracles(wt_test):
    rng = np.random.default_rng(3)
    m = assert_same(wt_test, swap_ids(noisy(wt_test, rng, 0.1), rng, 10))
    assert m["IDSW"] > 0


def test_fragmentations_match_oracles(wt_test):
    rng = np.random.default_rng(4)
    m = assert_same(wt_test, fragment(noisy(wt_test, rng, 0.1), rng, 15))
    assert m["Frag"] > 0


def test_everything_at_once_on_all_frames_matches_oracles(wildtrack):
    gt = wildtrack.ground_truth("all")
    rng = np.random.default_rng(5)
    pred = fragment(swap_ids(add_fps(drop(noisy(gt, rng, 0.25), rng, 0.1), rng, 500), rng, 20), rng, 20)
    assert_same(gt, pred)


@pytest.mark.parametrize("radius", [0.5, 2.0])
def test_other_radii_match_oracles(wt_test, radius):
    rng = np.random.default_rng(6)
    assert_same(wt_test, swap_ids(noisy(wt_test, rng, 0.3), rng, 5), radius)


# ---------------------------------------------------------------------------------------------
# seeded random scenes: crowded, so that gates overlap and the solver decides
# ---------------------------------------------------------------------------------------------
def random_case(seed):
    rng = np.random.default_rng(seed)
    n_ids, n_frames = int(rng.integers(1, 9)), int(rng.integers(1, 16))
    rows = []
    for i in range(n_ids):
        a, b = sorted(rng.integers(0, n_frames, 2))
        p = rng.uniform(0, 4, 2)
        for f in range(a, b + 1):
            p = p + rng.normal(0, 0.4, 2)
            rows.append((f * 5, i, p[0], p[1]))
    gt = pd.DataFrame(rows, columns=["frame", "id", "x", "y"])
    pred = noisy(gt, rng, float(rng.uniform(0.05, 0.8)))
    pred = drop(pred, rng, float(rng.uniform(0, 0.4)))
    if len(gt) and rng.random() < 0.7:
        pred = add_fps(pred if len(pred) else gt.iloc[:1], rng, int(rng.integers(1, 10)))
    perm = rng.permutation(max(n_ids, 1) + 3)
    pred["id"] = [perm[i] if i < perm.size else i for i in pred["id"]]
    if len(pred) and rng.random() < 0.5:
        pred = swap_ids(pred, rng, 2) if pred["id"].nunique() > 1 else pred
    return gt, pred.reset_index(drop=True)


def nonempty_case(seed):
    """The first non-empty random case from ``seed`` on (seeds 10 000 apart)."""
    while True:
        gt, pred = random_case(seed)
        if len(gt) and len(pred):
            return gt, pred
        seed += 10000


@pytest.mark.parametrize("seed", range(120))
def test_random_cases_match_oracles(seed):
    gt, pred = nonempty_case(seed)
    assert_same(gt, pred, radius=1.0)


@pytest.mark.parametrize("seed", range(20))
def test_random_cases_on_the_grid_match_oracles(seed):
    """Positions on 2.5 cm cells: equal distances (ties) happen; the same solver breaks them."""
    gt, pred = nonempty_case(1000 + seed)
    for df in (gt, pred):
        df["x"] = np.round(df["x"] / 0.025) * 0.025
        df["y"] = np.round(df["y"] / 0.025) * 0.025
    assert_same(gt, pred, radius=1.0)


# ---------------------------------------------------------------------------------------------
# the output contract
# ---------------------------------------------------------------------------------------------
def test_keys_are_stable_and_counts_are_ints(wt_test):
    m = track_metrics(wt_test, wt_test)
    assert tuple(m) == METRIC_KEYS
    for k in ("IDSW", "Frag", "MT", "PT", "ML"):
        assert isinstance(m[k], int)


def test_motp_is_100_minus_distance_over_radius(wt_test):
    rng = np.random.default_rng(7)
    s = score_tracks(wt_test, noisy(wt_test, rng, 0.1), radius=1.0)
    assert abs(s.metrics["MOTP"] - 100 * (1 - s.metrics["MOTP_m"])) < 1e-12


def test_moda_ignores_ids(wt_test):
    rng = np.random.default_rng(8)
    pred = noisy(wt_test, rng, 0.1)
    shuffled = pred.copy()
    shuffled["id"] = rng.permutation(len(pred))
    a, b = track_metrics(wt_test, pred), track_metrics(wt_test, shuffled)
    assert a["MODA"] == b["MODA"] and a["MODP"] == b["MODP"] and a["IDF1"] > b["IDF1"]


def test_no_predictions_gives_zero_recall_and_undefined_precision(wt_test):
    m = track_metrics(wt_test, wt_test.iloc[:0])
    assert m["recall"] == 0 and np.isnan(m["precision"]) and m["MOTA"] == 0 and m["HOTA"] == 0


def test_false_positives_without_gt_give_minus_infinite_accuracy(wt_test):
    m = track_metrics(wt_test.iloc[:0], wt_test)
    assert m["MOTA"] == float("-inf") and m["MODA"] == float("-inf") and np.isnan(m["recall"])
    assert oracle_motmetrics(wt_test.iloc[:0], wt_test, 1.0)["MOTA"] == float("-inf")


def test_identity_pruning_keeps_the_optimum():
    """IDTP from the pruned id matrix (each GT id's heaviest n prediction ids) equals the full one."""
    from scipy.optimize import linear_sum_assignment
    from mvbench.tracking.metrics import _top_columns
    rng = np.random.default_rng(11)
    for _ in range(30):
        n_g, n_p = int(rng.integers(1, 6)), int(rng.integers(1, 40))
        w = rng.integers(0, 5, (n_g, n_p)) * (rng.random((n_g, n_p)) < 0.5)
        g, p = np.nonzero(w)
        if g.size == 0:
            continue
        a, b = linear_sum_assignment(w, maximize=True)
        gg, pp, ww = _top_columns(g, p, w[g, p])
        rows, r = np.unique(gg, return_inverse=True)
        cols, c = np.unique(pp, return_inverse=True)
        m = np.zeros((rows.size, cols.size))
        m[r, c] = ww
        a2, b2 = linear_sum_assignment(m, maximize=True)
        assert m[a2, b2].sum() == w[a, b].sum()


def test_one_id_per_detection_stays_small_and_fast(wildtrack):
    import time
    gt = wildtrack.ground_truth("all")
    pred = gt.assign(id=np.arange(len(gt)))
    t = time.perf_counter()
    m = track_metrics(gt, pred)
    assert time.perf_counter() - t < 20 and m["IDSW"] > 0 and m["IDF1"] < 10


def test_per_frame_counts_sum_to_the_totals(wt_test):
    rng = np.random.default_rng(12)
    s = score_tracks(wt_test, swap_ids(add_fps(drop(noisy(wt_test, rng, 0.2), rng, 0.1), rng, 40), rng, 4))
    pf, c = s.per_frame, s.counts
    assert (pf["frame"] == s.frames).all()
    assert pf["switches"].sum() == c["num_switches"] == s.metrics["IDSW"]
    assert pf["misses"].sum() == c["num_misses"] and pf["false_positives"].sum() == c["num_false_positives"]
    assert pf["gt"].sum() == c["num_objects"] and pf["pred"].sum() == c["num_predictions"]
    assert abs(pf["dist_sum"].sum() / (pf["matches"].sum() + pf["switches"].sum()) - s.metrics["MOTP_m"]) < 1e-12
