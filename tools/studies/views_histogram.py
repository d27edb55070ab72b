"""How many cameras see each person: a synthetic set against the real Wildtrack
(the check behind `mvbench synth --density`).

    python tools/studies/views_histogram.py SYNTH_SET [--real DATASET_FOLDER]
    python tools/studies/views_histogram.py --fidelity [--real DATASET_FOLDER] [--seeds 8]

Real: the ground-truth positions of the real dataset's test split (and, for comparison, its train
split) projected through its own calibration with mvbench.views.visibility (a person is seen by a
camera when the foot point (x, y, 0) projects inside its image). Synthetic: the same rule as
recorded in the set's truth (``foot_in_image`` of every person inside the area, every frame).
Prints both histograms, medians, the share seen by two cameras or fewer, and the total-variation
distance TV = 1/2 sum |p - q| to each real split.

``--fidelity`` asks whether the walk model reproduces the histogram of whatever occupancy it is
given: it simulates (no rendering) 40-frame x 20-person Wildtrack-rig sets, pooled over seeds,
with each density -- uniform, the shipped ``wildtrack`` (train split), and, for this check only,
densities made the same way from each real split and from each 40-frame block of the real
sequence (never written anywhere, never a default) -- and prints each one's TV to the real train
and test splits and to the split or block it was made from. It also prints how far each
40-frame block of the real sequence is from the test split. Default real folder: $MVBENCH_TEST_DATA/wildtrack
or tests/data/wildtrack (the test data).
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import sys
from pathlib import Path

import numpy as np


def default_real() -> Path:
    base = os.environ.get("MVBENCH_TEST_DATA") or str(Path(__file__).resolve().parents[2] / "tests" / "data")
    return Path(base) / "wildtrack"


def real_views(root, split: str = "test") -> np.ndarray:
    """(N,) cameras seeing each GT person of ``split`` of a real dataset folder."""
    from mvbench.datasets import load_dataset
    from mvbench.views.visibility import ground_points, views_seeing
    ds = load_dataset(root)
    xy = ds.ground_truth(split)[["x", "y"]].to_numpy()
    return views_seeing(ds.cameras, ground_points(xy))


def synth_views(root) -> np.ndarray:
    """(N,) cameras whose image holds the foot point of each person inside the area, per frame,
    from a synthetic set's truth/frames/*.json."""
    counts = []
    for p in sorted((Path(root) / "truth" / "frames").glob("*.json")):
        for person in json.loads(p.read_text())["people"]:
            if person["inside"]:
                counts.append(sum(bool(v["foot_in_image"]) for v in person["views"]))
    return np.asarray(counts, dtype=np.int64)


def histogram(counts, n_views: int) -> np.ndarray:
    """Fraction of people seen by 0..n_views cameras."""
    h = np.bincount(np.asarray(counts, dtype=np.int64), minlength=n_views + 1)[: n_views + 1].astype(float)
    return h / max(h.sum(), 1.0)


def tv_distance(p, q) -> float:
    return 0.5 * float(np.abs(np.asarray(p) - np.asarray(q)).sum())


def _row(name, counts, n):
    h = histogram(counts, n)
    return (f"{name:<22} n={len(counts):>6}  median {np.median(counts):.0f}  <=2 views {100 * np.mean(counts <= 2):5.1f} %  "
            + " ".join(f"{x:5.3f}" for x in h))


def density_of_positions(xy, name: str):
    """A Density made from positions (N, 2) m exactly as tools/make/make_density.py made the shipped
    ``wildtrack`` one (its grid, cell, smoothing and floor, read from that file) -- used here for
    checks only, never written."""
    make = str(Path(__file__).resolve().parents[1] / "make")     # tools/make/make_density.py
    if make not in sys.path:
        sys.path.insert(0, make)
    from make_density import density_grid
    from mvbench.datasets.kinds import get_kind
    from mvbench.synth.density import Density, occupancy_density, shipped_path
    par = json.loads(shipped_path("wildtrack").read_text())["parameters"]
    grid = density_grid(get_kind("wildtrack").grid, par["cell_m"], "wildtrack")
    return Density(name, grid, occupancy_density(xy, grid, par["sigma_m"], par["floor"]))


def simulated_views(density, seeds: int, frames: int = 40, people: int = 20) -> np.ndarray:
    """Cameras seeing each inside person's foot point, pooled over ``seeds`` simulations of the
    Wildtrack rig (no rendering; the rule of the truth's ``foot_in_image``). None = uniform."""
    return np.concatenate([simulated_views_seed(density, s, frames, people) for s in range(seeds)])


@functools.lru_cache(maxsize=1)
def _wildtrack_rig():
    """The synthetic Wildtrack rig and its cameras at scale 0.1 (made once)."""
    from mvbench.synth.scene import make_rig
    rig = make_rig("wildtrack")
    return rig, rig.cameras(0.1)


def simulated_views_seed(density, seed: int, frames: int = 40, people: int = 20) -> np.ndarray:
    """One simulated set's views per inside person (seed ``100 + seed``, as :func:`simulated_views`)."""
    from mvbench.synth.people import simulate_people
    from mvbench.views.visibility import ground_points, views_seeing
    rig, cams = _wildtrack_rig()
    d = density.within(rig.grid.extent) if density is not None else None
    t = simulate_people(rig, frames, people, 0, np.random.default_rng(100 + seed), cameras=cams, density=d)
    xy = t.xy.reshape(-1, 2)
    return views_seeing(cams, ground_points(xy[rig.grid.contains(xy)]), distort=False)


#: single sets whose spread --fidelity reports (seeds 0..SINGLE_SETS-1)
SINGLE_SETS = 12


def fidelity(real: Path, seeds: int) -> None:
    """Print the --fidelity tables (see the module docstring)."""
    from mvbench.datasets import load_dataset
    from mvbench.synth.density import resolve_density
    from mvbench.synth.scene import make_rig
    from mvbench.views.visibility import ground_points, views_seeing
    ds = load_dataset(real)
    if not ds.kind.startswith("wildtrack"):
        print(f"views_histogram: error: --fidelity simulates the Wildtrack rig; {real} is a {ds.kind} folder",
              file=sys.stderr)
        raise SystemExit(2)
    gt = ds.ground_truth(ds.split("train") + ds.split("test"))
    xy = gt[["x", "y"]].to_numpy()
    views = views_seeing(ds.cameras, ground_points(xy))
    test_frames = set(ds.split("test"))
    is_test = gt["frame"].isin(test_frames).to_numpy()
    h = {"train": histogram(views[~is_test], 7), "test": histogram(views[is_test], 7)}
    frames = sorted(gt["frame"].unique())
    blocks = [frames[i:i + 40] for i in range(0, len(frames), 40)]
    sel = {f"frames {b[0]}..{b[-1]}": gt["frame"].isin(b).to_numpy() for b in blocks}
    print(f"real: {real}  ({len(frames)} frames; test split {min(test_frames)}..{max(test_frames)})")
    print("real 40-frame blocks:  median  <=2 views  TV to test  TV to the rest of the sequence")
    for name, m in sel.items():
        hb = histogram(views[m], 7)
        print(f"  {name:<18} {np.median(views[m]):5.0f}  {100 * np.mean(views[m] <= 2):7.1f} %  "
              f"{tv_distance(hb, h['test']):10.3f}  {tv_distance(hb, histogram(views[~m], 7)):10.3f}")
    print(f"  all {len(frames)} frames pooled (test included): TV to test {tv_distance(histogram(views, 7), h['test']):.3f}")
    rig = make_rig("wildtrack")
    rows = [("uniform", None, None), ("wildtrack (shipped; train split)", resolve_density("wildtrack", rig), h["train"]),
            ("train split (rebuilt)", density_of_positions(xy[~is_test], "train"), h["train"]),
            ("test split (check only)", density_of_positions(xy[is_test], "test"), h["test"])]
    rows += [(f"{name} (check only)", density_of_positions(xy[m], name), histogram(views[m], 7)) for name, m in sel.items()]
    print(f"simulated, {seeds} seeds x 40 frames x 20 people; density made from:")
    print("  " + f"{'':<36} median  <=2 views  TV to train  TV to test  TV to its own source")
    singles = []
    for i, (name, dens, own) in enumerate(rows):
        runs = [simulated_views_seed(dens, s) for s in range(max(seeds, SINGLE_SETS if 1 <= i <= 3 else 0))]
        v = np.concatenate(runs[:seeds])
        hs = histogram(v, 7)
        own_s = "-" if own is None else f"{tv_distance(hs, own):.3f}"
        print(f"  {name:<36} {np.median(v):5.0f}  {100 * np.mean(v <= 2):7.1f} %  {tv_distance(hs, h['train']):10.3f}  "
              f"{tv_distance(hs, h['test']):10.3f}  {own_s:>10}")
        if 1 <= i <= 3:       # the shipped density, the rebuilt train one, the test one
            singles.append((name, np.array([tv_distance(histogram(r, 7), own) for r in runs[:SINGLE_SETS]])))
    print(f"single sets (40 frames x 20 people), {SINGLE_SETS} seeds each: TV to the split the density was made from")
    for name, tv in singles:
        print(f"  {name:<36} median {np.median(tv):.3f}  largest {tv.max():.3f}  <= 0.15: {int((tv <= 0.15).sum())} of {tv.size}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("synth_set", nargs="?")
    ap.add_argument("--real", default=None, help="real dataset folder (default: the test data's wildtrack)")
    ap.add_argument("--fidelity", action="store_true", help="simulate with densities made from each split and block")
    ap.add_argument("--seeds", type=int, default=8, help="simulations pooled per density (--fidelity)")
    a = ap.parse_args(argv)
    real = Path(a.real) if a.real else default_real()
    if a.fidelity:
        fidelity(real, a.seeds)
        return 0
    if a.synth_set is None:
        ap.error("give SYNTH_SET or --fidelity")
    syn = synth_views(a.synth_set)
    test, train = real_views(real, "test"), real_views(real, "train")
    n = int(max(syn.max(initial=0), test.max(initial=0), train.max(initial=0)))
    print(f"{'views seen by':<22} {'':>8} {'':>9} {'':>17}      " + " ".join(f"{k:>5d}" for k in range(n + 1)))
    print(_row("synthetic", syn, n))
    print(_row("real test", test, n))
    print(_row("real train", train, n))
    hs = histogram(syn, n)
    print(f"TV(synthetic, real test)  = {tv_distance(hs, histogram(test, n)):.3f}")
    print(f"TV(synthetic, real train) = {tv_distance(hs, histogram(train, n)):.3f}")
    print(f"TV(real train, real test) = {tv_distance(histogram(train, n), histogram(test, n)):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
