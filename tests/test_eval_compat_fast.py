"""The compat modes solve all frames at once where the reference's matching is
certain, and frame by frame (scipy's algorithm, Hungarian.m's padding) elsewhere; results must
be identical to solving every frame with the reference's own solver, and no scipy import."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from mvbench.evaluation.compat import reference as compat
from mvbench.evaluation.compat.batch import CertainPairs, segment_sums
from mvbench.evaluation.matching.lsap import linear_sum_assignment

FIELDS = ("frames", "n_gt", "n_pred", "tp", "sim", "gt_idx", "pred_idx", "dist")


def _tie_matrix(rng, t):
    a, b = rng.integers(1, 9, 2)
    kind = t % 4
    if kind == 0:
        return rng.integers(0, 4, (a, b)).astype(float)
    if kind == 1:
        return np.where(rng.random((a, b)) < 0.6, 1e6, rng.integers(0, 21, (a, b))).astype(float)
    g, p = rng.integers(0, 30, (a, 2)), rng.integers(0, 30, (b, 2))
    d = np.hypot(g[:, None, 0] - p[None, :, 0], g[:, None, 1] - p[None, :, 1])
    if kind == 2:
        return np.where(d > 20, 1e6, d)
    return np.where(d > 20, np.inf, d)


def test_lsap_port_returns_scipy_assignment_on_tie_heavy_matrices():
    from scipy.optimize import linear_sum_assignment as scipy_lsa
    rng = np.random.default_rng(0)
    checked = 0
    for t in range(2000):
        c = _tie_matrix(rng, t)
        try:
            want = scipy_lsa(c)
        except ValueError:
            with pytest.raises(ValueError):
                linear_sum_assignment(c)
            continue
        got = linear_sum_assignment(c)
        assert np.array_equal(want[0], got[0]) and np.array_equal(want[1], got[1]), (c, want, got)
        checked += 1
    assert checked > 1500


def test_compiled_solver_is_scipys_own_and_loads_without_scipy_optimize():
    """lsap.compiled() is the function scipy.optimize exports, loaded in a process that never
    imports the scipy.optimize package (a fresh interpreter says which modules it loaded)."""
    code = ("import sys, numpy as np; from mvbench.evaluation.matching.lsap import compiled, solve; fn = compiled(); "
            "print(fn is not None, 'scipy.optimize' in sys.modules, solve(np.array([[1., 2.], [2., 1.]]))[1].tolist())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "False", "[0,", "1]"], out
    import scipy.optimize
    from mvbench.evaluation.matching.lsap import compiled
    assert compiled() is scipy.optimize.linear_sum_assignment


def test_solve_gives_the_same_answer_before_and_after_it_switches_to_scipy(monkeypatch):
    """Where scipy's compiled module cannot be loaded alone, solve() runs the restatement until it
    has cost SCIPY_AFTER_S, then scipy: the same pairs, maximize included, so a bootstrap's
    thousands of assignments never change a number."""
    from mvbench.evaluation.matching import lsap
    rng = np.random.default_rng(4)
    mats = [_tie_matrix(rng, t) for t in range(400)]
    mats = [c for c in mats if np.isfinite(c).all()]
    monkeypatch.setattr(lsap, "compiled", lambda: None)       # the fallback path: as if scipy's layout changed
    monkeypatch.setattr(lsap, "_spent", [0.0])
    monkeypatch.setattr(lsap, "SCIPY_AFTER_S", float("inf"))
    before = [(lsap.solve(c), lsap.solve(c, maximize=True)) for c in mats]
    assert lsap._spent[0] > 0
    monkeypatch.setattr(lsap, "SCIPY_AFTER_S", 0.0)
    calls = []
    import scipy.optimize
    real = scipy.optimize.linear_sum_assignment
    monkeypatch.setattr(scipy.optimize, "linear_sum_assignment", lambda *a, **k: calls.append(1) or real(*a, **k))
    after = [(lsap.solve(c), lsap.solve(c, maximize=True)) for c in mats]
    assert len(calls) == 2 * len(mats) > 300                 # scipy answered every one of them
    for (a0, a1), (b0, b1) in zip(before, after):
        for x, y in ((a0, b0), (a1, b1)):
            assert np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1])


def test_lsap_port_handles_empty_and_tall_matrices():
    r, c = linear_sum_assignment(np.zeros((0, 3)))
    assert r.size == c.size == 0
    r, c = linear_sum_assignment(np.array([[3.0], [1.0], [2.0]]))
    assert r.tolist() == [1] and c.tolist() == [0]


def test_segment_sums_equal_one_numpy_sum_per_frame():
    rng = np.random.default_rng(1)
    lens = rng.integers(1, 140, 60)
    v = rng.random(lens.sum()) * 1e3
    seg = np.repeat(np.arange(60) * 2, lens)             # frames 0, 2, 4, ...: some frames have no run
    out = segment_sums(v, seg, 120)
    starts = np.r_[0, np.cumsum(lens)[:-1]]
    for k, (s, n) in enumerate(zip(starts, lens)):
        assert out[2 * k] == np.sum(v[s:s + n])          # bit for bit
    assert (out[1::2] == 0).all()


def _case(rng, t):
    nf = int(rng.integers(1, 30))
    spread = float(rng.choice([10, 30, 60, 200]))
    gf = np.repeat(np.arange(nf) * 5, rng.integers(0, 12, nf))
    pf = np.repeat(np.arange(nf) * 5 + rng.choice([0, 0, 0, 1], nf), rng.integers(0, 12, nf))
    gc = rng.uniform(0, spread, (gf.size, 2))
    near = gc[rng.integers(0, max(gf.size, 1), pf.size)] if gf.size else rng.uniform(0, spread, (pf.size, 2))
    pc = np.where(rng.random((pf.size, 1)) < 0.7, near + rng.normal(0, 6, (pf.size, 2)),
                  rng.uniform(0, spread, (pf.size, 2)))
    if t % 2 == 0:                                       # integer grid: ties, pairs at exactly td
        gc, pc = np.rint(gc), np.rint(pc)
    perm = rng.permutation(pf.size)
    return gf, gc, pf[perm], pc[perm], float(rng.choice([20.0, 20.0, 5.0, 40.0]))


def _all_hard(gt_fi, gc, pr_fi, pc, td, hard, matlab):
    z = np.zeros(0, np.int64)
    return CertainPairs(np.ones_like(hard), z, z, np.zeros(0), z)


@pytest.mark.parametrize("fn", ["pyeval_frames", "matlab_frames"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_compat_batched_frames_equal_the_reference_solver_frame_by_frame(fn, seed, monkeypatch):
    rng = np.random.default_rng(seed)
    cases = [_case(rng, t) for t in range(150)]
    batched = [getattr(compat, fn)(*c[:4], c[4]) for c in cases]
    monkeypatch.setattr(compat, "certain_pairs", _all_hard)   # every frame through the per-frame solver
    for c, a in zip(cases, batched):
        b = getattr(compat, fn)(*c[:4], c[4])
        for k in FIELDS:
            assert np.array_equal(getattr(a, k), getattr(b, k)), (fn, k)
        assert a.notes == b.notes


def test_compat_modes_do_not_import_scipy(tmp_path):
    np.savetxt(tmp_path / "gt.txt", [[0, 10, 10], [0, 40, 40], [5, 12, 12]], fmt="%d")
    np.savetxt(tmp_path / "pred.txt", [[0, 11, 10], [0, 45, 40], [0, 44, 41], [5, 30, 30]], fmt="%d")
    code = ("import sys; from mvbench.evaluation.run import evaluate_files as e\n"
            f"for m in ('pyeval', 'matlab'): e([{str(tmp_path / 'pred.txt')!r}], gt={str(tmp_path / 'gt.txt')!r}, "
            "compat=m, bootstrap=0)\n"
            "print(sorted(k for k in sys.modules if k.startswith('scipy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
