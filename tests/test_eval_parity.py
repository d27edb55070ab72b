"""Seeded parity suite: mvbench against small, independent brute-force references written here.

- strict: max number of pairs with d <= r, then min total distance, by enumerating matchings.
- pyeval: per predicted frame, the assignment of size min(n_gt, n_pred) minimising the cost with
  d > td replaced by 1e6 (enumerated), keeping pairs with cost < td; frames after the last
  predicted frame that has GT are skipped; non-positive results become 0.
- matlab: Hungarian.m pads the condensed matrix with cnum = P - (greedy row-major stars) extra
  rows/columns of cost Pmax, so its optimum is the matching of >= g (greedy stars on the real
  block) pairs minimising sum(d - Pmax); all frames with predictions count; MODA may be < 0.

Coordinates are random floats (no exact ties, so the optimum is unique).
"""
from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

import mvbench
from mvbench.evaluation.compat.reference import hungarian_m, munkres

R = 0.5
TD = 20.0


def _matchings(fin: np.ndarray):
    """Every matching (list of (i, j)) of the bipartite graph ``fin`` (tiny)."""
    n, m = fin.shape

    def rec(i, used):
        if i == n:
            yield []
            return
        yield from rec(i + 1, used)
        for j in range(m):
            if fin[i, j] and j not in used:
                for rest in rec(i + 1, used | {j}):
                    yield [(i, j)] + rest
    yield from rec(0, frozenset())


def brute_strict_frame(g, p, r=R):
    d = np.hypot(g[:, None, 0] - p[None, :, 0], g[:, None, 1] - p[None, :, 1])
    best = (0, 0.0)
    for mt in _matchings(d <= r):
        k, s = len(mt), sum(d[i, j] for i, j in mt)
        if k > best[0] or (k == best[0] and s < best[1] - 1e-12):
            best = (k, s)
    return best


def brute_pyeval_frame(g, p, td=TD):
    d = np.hypot(g[:, None, 0] - p[None, :, 0], g[:, None, 1] - p[None, :, 1])
    n, m = d.shape
    if n == 0 or m == 0:
        return 0, 0.0
    cost = np.where(d > td, 1e6, d)
    best = None
    if n <= m:
        cands = ([(i, js[i]) for i in range(n)] for js in itertools.permutations(range(m), n))
    else:
        cands = ([(is_[j], j) for j in range(m)] for is_ in itertools.permutations(range(n), m))
    for pairs in cands:
        s = sum(cost[i, j] for i, j in pairs)
        if best is None or s < best[0] - 1e-9:
            best = (s, pairs)
    kept = [(i, j) for i, j in best[1] if cost[i, j] < td]
    return len(kept), sum(1 - d[i, j] / td for i, j in kept)


def _greedy(fin):
    used, k = set(), 0
    for i in range(fin.shape[0]):
        for j in range(fin.shape[1]):
            if fin[i, j] and j not in used:
                used.add(j)
                k += 1
                break
    return k


def brute_matlab_frame(g, p, td=TD):
    """(optimal key, {k: sim} of every optimal matching, Pmax) of the Hungarian.m model.

    Several optima exist when the edge at d = Pmax is optional (it has zero weight); which one
    MATLAB returns is then up to its Munkres tie-breaking.
    """
    d = np.hypot(g[:, None, 0] - p[None, :, 0], g[:, None, 1] - p[None, :, 1])
    fin = d <= td
    if not fin.any():
        return 0.0, {0: 0.0}, 0.0
    rows, cols = np.flatnonzero(fin.any(1)), np.flatnonzero(fin.any(0))
    b, f = d[np.ix_(rows, cols)], fin[np.ix_(rows, cols)]
    need, pmax = _greedy(f), b[f].max()
    sols = []
    for mt in _matchings(f):
        if len(mt) >= need:
            sols.append((sum(b[i, j] - pmax for i, j in mt), len(mt),
                         sum(1 - b[i, j] / td for i, j in mt if b[i, j] < td)))
    best = min(k for k, _, _ in sols)
    return best, {n: s for k, n, s in sols if k <= best + 1e-9}, pmax


def _check_matlab_frame(tp, sim, g, p):
    """mvbench's (tp, sim) for a frame is one of the optimal solutions of the brute-force model."""
    key, opt, pmax = brute_matlab_frame(g, p)
    assert tp in opt, (tp, opt)
    assert sim == pytest.approx(opt[tp], abs=1e-9)
    sum_d = (tp - sim) * TD
    assert sum_d - pmax * tp == pytest.approx(key, abs=1e-7)
    return len(opt) > 1


def _random_case(rng, n_frames, max_n, spread):
    rows_g, rows_p = [], []
    for f in range(n_frames):
        ng, npr = rng.integers(0, max_n + 1, 2)
        centre = rng.uniform(0, 3, 2)
        g = centre + rng.uniform(-spread, spread, (ng, 2))
        # predictions: some near GT points, some anywhere in the cluster
        near = g[rng.integers(0, max(ng, 1), npr)] + rng.normal(0, 0.25, (npr, 2)) if ng else \
            centre + rng.uniform(-spread, spread, (npr, 2))
        p = np.where(rng.random((npr, 1)) < 0.7, near, centre + rng.uniform(-spread, spread, (npr, 2)))
        rows_g += [(f * 5, *xy) for xy in g]
        rows_p += [(f * 5, *xy) for xy in p]
    mk = lambda rows: pd.DataFrame(rows, columns=["frame", "x", "y"]).astype({"frame": np.int64})
    return mk(rows_g), mk(rows_p)


def _frames(df, f):
    return df[df["frame"] == f][["x", "y"]].to_numpy()


@pytest.mark.parametrize("seed", range(12))
def test_strict_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    gt, pred = _random_case(rng, 25, 5, 0.6)
    res = mvbench.evaluate(gt, pred, frames=range(0, 125, 5))
    pf = res.per_frame.set_index("frame")
    for f in range(0, 125, 5):
        k, s = brute_strict_frame(_frames(gt, f), _frames(pred, f))
        assert pf.loc[f, "tp"] == k
        assert pf.loc[f, "sim"] == pytest.approx(k - s / R, abs=1e-9)


@pytest.mark.parametrize("seed", range(12))
def test_pyeval_matches_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    gt, pred = _random_case(rng, 20, 5, 0.6)
    res = mvbench.evaluate(gt, pred, compat="pyeval")      # cells = metres / 0.025
    pf = res.per_frame.set_index("frame")
    pframes = sorted(set(pred["frame"]))
    with_gt = [f for f in pframes if (gt["frame"] == f).any()]
    last = pframes.index(with_gt[-1]) if with_gt else -1
    assert list(pf.index) == pframes[: last + 1]
    tp = fp = fn = n = 0
    sim = 0.0
    for f in pframes[: last + 1]:
        g, p = _frames(gt, f) / 0.025, _frames(pred, f) / 0.025
        k, s = brute_pyeval_frame(g, p)
        assert pf.loc[f, "tp"] == k and pf.loc[f, "sim"] == pytest.approx(s, abs=1e-9)
        tp, fp, fn, n, sim = tp + k, fp + len(p) - k, fn + len(g) - k, n + len(g), sim + s
    moda = 100 * (1 - (fn + fp) / n)
    assert res.metrics["MODA"] == pytest.approx(max(moda, 0.0), abs=1e-9)
    assert res.metrics["MODP"] == pytest.approx(100 * sim / tp if tp else 0.0, abs=1e-9)


@pytest.mark.parametrize("seed", range(12))
def test_matlab_matches_brute_force(seed):
    rng = np.random.default_rng(200 + seed)
    gt, pred = _random_case(rng, 20, 6, 0.7)
    res = mvbench.evaluate(gt, pred, compat="matlab")
    pf = res.per_frame.set_index("frame")
    assert list(pf.index) == sorted(set(pred["frame"]))
    tp = fp = fn = n = 0
    for f in pf.index:
        g, p = _frames(gt, f) / 0.025, _frames(pred, f) / 0.025
        k = int(pf.loc[f, "tp"])
        _check_matlab_frame(k, pf.loc[f, "sim"], g, p)
        tp, fp, fn, n = tp + k, fp + len(p) - k, fn + len(g) - k, n + len(g)
    if n:
        assert res.metrics["MODA"] == pytest.approx(100 * (1 - (fn + fp) / n), abs=1e-9)


def test_matlab_padding_is_order_dependent():
    # gt0-p0 at 1, gt0-p1 and gt1-p0 at 19, gt1-p1 no edge: the maximum matching has 2 pairs
    a = np.array([[1.0, 19.0], [19.0, np.inf]])
    r, c, _ = hungarian_m(a)
    assert list(zip(r, c)) == [(0, 0)]                    # greedy stars 1 -> pads 1 -> 1 match
    r, c, _ = hungarian_m(a[::-1])
    assert sorted(zip(r, c)) == [(0, 0), (1, 1)]         # rows swapped: greedy finds 2 -> 2


@pytest.mark.parametrize("seed", range(20))
def test_munkres_port_finds_an_optimum(seed):
    from scipy.optimize import linear_sum_assignment
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    c = np.round(rng.uniform(0, 20, (n, n)), int(rng.integers(0, 3)))   # rounding creates ties
    c[rng.random((n, n)) < 0.3] = np.inf
    c[np.arange(n), rng.permutation(n)] = np.round(rng.uniform(0, 20, n), 1)   # feasible
    star = munkres(c)
    assert (star.sum(0) == 1).all() and (star.sum(1) == 1).all()
    r, cc = linear_sum_assignment(c)
    assert c[star].sum() == pytest.approx(c[r, cc].sum(), abs=1e-9)


def test_matlab_on_integer_grid_ties_is_an_optimum_of_the_model():
    # dense integer-cell frames (many equal distances): always one of the model's optima
    rng = np.random.default_rng(7)
    for _ in range(60):
        ng, npr = rng.integers(1, 7, 2)
        g = rng.integers(0, 30, (ng, 2)).astype(float)
        p = rng.integers(0, 30, (npr, 2)).astype(float)
        d = np.hypot(g[:, None, 0] - p[None, :, 0], g[:, None, 1] - p[None, :, 1])
        r, c, _ = hungarian_m(np.where(d > TD, np.inf, d))
        assert len(set(r)) == len(r) and len(set(c)) == len(c) and (d[r, c] <= TD).all()
        _check_matlab_frame(len(r), sum(1 - d[i, j] / TD for i, j in zip(r, c) if d[i, j] < TD), g, p)


@pytest.mark.parametrize("seed", range(5))
def test_small_assignment_solver_is_optimal(seed):
    from scipy.optimize import linear_sum_assignment
    from mvbench.evaluation.matching.strict import min_cost_assignment
    rng = np.random.default_rng(seed)
    for _ in range(200):
        n, m = rng.integers(1, 9, 2)
        c = np.round(rng.uniform(0, 5, (n, m)), int(rng.integers(0, 3)))      # with ties
        r, cc = min_cost_assignment(c)
        assert len(r) == min(n, m) and len(set(r)) == len(r) and len(set(cc)) == len(cc)
        r2, c2 = linear_sum_assignment(c)
        assert c[r, cc].sum() == pytest.approx(c[r2, c2].sum(), abs=1e-9)


def test_connected_components_labels():
    from mvbench.evaluation.matching.strict import connected_components
    lab = connected_components(np.array([0, 1, 3, 5]), np.array([1, 2, 4, 6]), 8)
    groups = {tuple(np.flatnonzero(lab == k)) for k in np.unique(lab)}
    assert groups == {(0, 1, 2), (3, 4), (5, 6), (7,)}


@pytest.mark.parametrize("frame_step", [1, 10 ** 6])     # dense key table / sorted-key fallback
def test_spatial_hash_pairs_equal_kdtree_pairs(frame_step):
    from scipy.spatial import cKDTree
    from mvbench.evaluation.matching.strict import candidate_pairs
    rng = np.random.default_rng(3)
    gf, pf = rng.integers(0, 50, 3000) * frame_step, rng.integers(0, 50, 3000) * frame_step
    g, p = rng.uniform(-3, 9, (3000, 2)), rng.uniform(-3, 9, (3000, 2))
    gi, pj, d = candidate_pairs(gf, g, pf, p, 0.5)
    m = cKDTree(np.c_[g, gf / frame_step * 10.0]).sparse_distance_matrix(
        cKDTree(np.c_[p, pf / frame_step * 10.0]), 0.5, output_type="ndarray")
    assert set(zip(gi.tolist(), pj.tolist())) == set(zip(m["i"].tolist(), m["j"].tolist())) and len(gi) > 500


def test_against_original_hungarian_m_under_octave(tmp_path):
    """Optional: MVBENCH_MVDET_DEVKIT=<folder holding MVDet's utils/Hungarian.m> and octave-cli."""
    import os
    import shutil
    import subprocess
    devkit = os.environ.get("MVBENCH_MVDET_DEVKIT")
    if not devkit or not shutil.which("octave-cli"):
        pytest.skip("set MVBENCH_MVDET_DEVKIT to MVDet's motchallenge-devkit/utils and install octave")
    rng = np.random.default_rng(11)
    cases = []
    for _ in range(400):
        ng, npr = rng.integers(1, 9, 2)
        g = rng.integers(0, rng.integers(10, 60), (ng, 2)).astype(float)
        p = rng.integers(0, 60, (npr, 2)).astype(float)
        d = np.hypot(g[:, None, 0] - p[None, :, 0], g[:, None, 1] - p[None, :, 1])
        cases.append(np.where(d > TD, np.inf, d))
    width = max(c.size for c in cases) + 3
    lines = []
    for i, c in enumerate(cases):
        v = np.where(np.isinf(c), -1.0, c).ravel().tolist()
        lines.append(" ".join(repr(float(x)) for x in [i, *c.shape, *v] + [0.0] * (width - c.size - 3)))
    (tmp_path / "cases.txt").write_text("\n".join(lines) + "\n")
    script = ("addpath('%s'); data = load('cases.txt'); fid = fopen('out.txt', 'w');"
              "for k = 1:rows(data); n = data(k,2); m = data(k,3); A = reshape(data(k,4:3+n*m), m, n)';"
              "A(A<0) = Inf; [Mt, ~] = Hungarian(A); [u, v] = find(Mt); fprintf(fid, '%%d', data(k,1));"
              "fprintf(fid, ' %%d %%d', [u'-1; v'-1]); fprintf(fid, '\\n'); end; fclose(fid);") % devkit
    subprocess.run(["octave-cli", "-q", "--eval", script], cwd=tmp_path, check=True, capture_output=True)
    n_slow = 0
    for line in (tmp_path / "out.txt").read_text().splitlines():
        t = list(map(int, line.split()))
        c = cases[t[0]]
        ref = sorted(zip(t[1::2], t[2::2]))
        r, cc, slow = hungarian_m(c)
        mine = sorted(zip(r.tolist(), cc.tolist()))
        assert len(mine) == len(ref)
        assert sum(c[i, j] for i, j in mine) == pytest.approx(sum(c[i, j] for i, j in ref), abs=1e-9)
        if slow:                       # the Munkres port must pick the very same pairs
            n_slow += 1
            assert mine == ref
    assert n_slow > 0


@pytest.mark.parametrize("seed", range(6))
def test_strict_matches_brute_force_on_integer_grid_ties(seed):
    # integer 2.5 cm cells: equal distances and pairs at exactly 0.5 m are common
    rng = np.random.default_rng(500 + seed)
    rows_g, rows_p = [], []
    for f in range(30):
        for _ in range(rng.integers(0, 6)):
            rows_g.append((f, *(rng.integers(0, 40, 2) * 0.025)))
        for _ in range(rng.integers(0, 6)):
            rows_p.append((f, *(rng.integers(0, 40, 2) * 0.025)))
    mk = lambda rows: pd.DataFrame(rows, columns=["frame", "x", "y"]).astype({"frame": np.int64})
    gt, pred = mk(rows_g), mk(rows_p)
    res = mvbench.evaluate(gt, pred, frames=range(30))
    pf = res.per_frame.set_index("frame")
    for f in range(30):
        k, s = brute_strict_frame(_frames(gt, f), _frames(pred, f), R + 1e-9)
        assert pf.loc[f, "tp"] == k
        assert pf.loc[f, "sim"] == pytest.approx(k - s / R, abs=1e-9)
