"""The sorting helpers of the scored evaluation and the frame sets give what numpy's general
functions give: np.unique / np.union1d (frameset), np.lexsort ranks (position_in_group), the
(round, prediction) grouping of the greedy matching (greedy_groups), np.unique(axis=0) row
counts (duplicate_rows)."""
from __future__ import annotations

import numpy as np
import pytest

from mvbench.evaluation.files.checks import duplicate_rows
from mvbench.evaluation.files.frameset import distinct, union
from mvbench.evaluation.scored.matching import greedy_groups, position_in_group


@pytest.mark.parametrize("seed", range(6))
def test_distinct_and_union_are_numpys(seed):
    rng = np.random.default_rng(seed)
    for a in (rng.integers(-5, 50, rng.integers(0, 300)), rng.normal(size=rng.integers(0, 40)).round(1),
              rng.integers(0, 3, (4, 5)), np.zeros(0, np.int64), np.array([7]),
              np.array([2.0, np.nan, 1.0, np.nan, 2.0, np.inf, -np.inf]), np.array([np.nan, np.nan]),
              np.array(["seq2", "seq1", "seq2"], dtype=object)):
        got, want = distinct(a), np.unique(a)
        assert got.dtype == want.dtype and np.array_equal(got, want, equal_nan=a.dtype.kind == "f")
        if a.dtype == object:
            continue
        b = rng.integers(-5, 50, rng.integers(0, 100))
        got, want = union(a, b), np.union1d(a, b)
        assert got.dtype == want.dtype and np.array_equal(got, want, equal_nan=a.dtype.kind == "f")


@pytest.mark.parametrize("n_groups", [1, 7, 300, 70_000])
def test_position_in_group_is_the_lexsort_rank(n_groups):
    rng = np.random.default_rng(n_groups)
    n = 5_000
    group = rng.integers(0, n_groups, n)
    key = rng.integers(0, 50, n)                                  # many ties: broken by index
    order = np.lexsort((key, group))
    want = np.empty(n, np.int64)
    start = np.r_[0, np.cumsum(np.bincount(group, minlength=n_groups))[:-1]]
    want[order] = np.arange(n) - start[group[order]]
    assert np.array_equal(position_in_group(group, key, n_groups), want)
    assert np.array_equal(position_in_group(group, key, n_groups, np.argsort(key, kind="stable")), want)


@pytest.mark.parametrize("rounds", [3, 300, 70_000])
def test_greedy_groups_orders_edges_by_round_then_prediction(rounds):
    rng = np.random.default_rng(rounds)
    n_pred = 80_000
    frame_rank = rng.integers(0, rounds, n_pred)
    pj = np.concatenate([np.sort(rng.integers(0, n_pred, 20_000)) for _ in range(4)])   # runs, as candidates come
    rng.shuffle(pj[:5_000])                                       # and a part in no order
    g = greedy_groups(pj, frame_rank)
    assert np.array_equal(np.sort(g), np.arange(pj.size))
    key = frame_rank[pj[g]] * np.int64(n_pred) + pj[g]
    assert (np.diff(key) >= 0).all()


@pytest.mark.parametrize("seed", range(5))
def test_duplicate_rows_counts_what_unique_rows_count(seed):
    rng = np.random.default_rng(seed)
    n = 400
    df = {"frame": rng.integers(0, 5, n), "x": rng.integers(0, 4, n) * 0.5, "y": rng.integers(0, 4, n) * 0.25}
    df["x"][rng.random(n) < 0.1] = -0.0                          # -0.0 is 0.0
    rows = np.column_stack([df["frame"].astype(np.float64), df["x"] + 0.0, df["y"] + 0.0])
    assert duplicate_rows(df) == n - np.unique(rows, axis=0).shape[0] > 0
