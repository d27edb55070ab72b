"""Scale: the memory- and time-saving paths of strict matching give the same
pairs, matches and counts as the plain ones."""
import numpy as np
import pytest

from mvbench.evaluation.matching import buckets
from mvbench.evaluation.matching import strict as matching


def _points(rng, n, frames, grid=False):
    fi = np.sort(rng.integers(0, frames, n))
    xy = rng.uniform(0, 12, (n, 2))
    if grid:                                    # 2.5 cm cells: equal distances, ties
        xy = np.round(xy / 0.025) * 0.025
    return fi, xy


def _pairs_with(monkeypatch, table_keys, per_row, args):
    monkeypatch.setattr(buckets, "TABLE_KEYS", table_keys)
    monkeypatch.setattr(buckets, "BITMAP_PER_ROW", per_row)
    return matching.candidate_pairs(*args)


@pytest.mark.parametrize("grid", [False, True])
def test_bucket_lookups_table_bitmap_search_give_same_pairs(monkeypatch, grid):
    rng = np.random.default_rng(3)
    args = (*_points(rng, 3000, 40, grid), *_points(rng, 3100, 40, grid), 0.5)
    monkeypatch.setattr(matching, "BLOCK", 257)        # several blocks per neighbour offset
    ref = _pairs_with(monkeypatch, 1 << 40, 0, args)    # dense table
    for table_keys, per_row in ((0, 1 << 20), (0, 0)):  # bitmap, binary search
        got = _pairs_with(monkeypatch, table_keys, per_row, args)
        for a, b in zip(ref, got):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)


def test_candidate_pairs_blocks_do_not_change_pair_order(monkeypatch):
    rng = np.random.default_rng(5)
    args = (*_points(rng, 2000, 10, True), *_points(rng, 2000, 10, True), 0.5)
    ref = matching.candidate_pairs(*args)
    monkeypatch.setattr(matching, "BLOCK", 100)
    for a, b in zip(ref, matching.candidate_pairs(*args)):
        np.testing.assert_array_equal(a, b)


def test_matching_overwrite_gives_same_matches():
    rng = np.random.default_rng(7)
    gi, pj, d = matching.candidate_pairs(*_points(rng, 4000, 30, True), *_points(rng, 4000, 30, True), 0.5)
    ref = matching.max_matching_min_cost(gi, pj, d)
    got = matching.max_matching_min_cost(gi.copy(), pj.copy(), d.copy(), overwrite=True)
    assert len(ref) > 0
    for f in ("gt", "pred", "dist"):
        np.testing.assert_array_equal(getattr(ref, f), getattr(got, f))


def test_local_index_combined_key_matches_row_version():
    rng = np.random.default_rng(11)
    comp = rng.integers(0, 50, 2000)
    node = rng.integers(0, 300, 2000)
    for a, b in zip(matching.local_index(comp, node), matching._local_index_rows(comp, node)):
        np.testing.assert_array_equal(a, b)


def test_duplicate_rows_counts_signed_zero_and_repeats():
    from mvbench.evaluation.files.checks import duplicate_rows

    df = {"frame": np.array([0, 0, 0, 1, 1]), "x": np.array([0.0, -0.0, 1.0, 1.0, 1.0]),
          "y": np.array([2.0, 2.0, 2.0, 2.0, 2.0])}
    assert duplicate_rows(df) == 2
