"""mvbench synth --density and each layout's own outside files."""
from __future__ import annotations

import hashlib
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("cv2")

from mvbench.errors import MvbenchError, UsageError  # noqa: E402
from mvbench.synth.density import load_density, resolve_density, shipped_path  # noqa: E402
from mvbench.synth.scene import MARKER, make_rig, synth  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools" / "studies"))    # views_histogram.py
sys.path.insert(0, str(REPO / "tools" / "make"))       # make_density.py
import views_histogram as vh  # noqa: E402

#: sha256 over (name, sha256 of the text with numbers at 9 decimal places) of the non-image files
#: (images and id masks depend on the OpenCV encoder; the marker names the mvbench version) of three small sets written by mvbench before
#: --density existed: synth(OUT, rig=R, frames=3, people=10, outside=4, scale=0.1, seed=7).
#: (Pinned as raw bytes first; re-pinned with rounded numbers from the same code when a machine
#: with another CPU's BLAS kernels wrote extrinsics differing in their last bits.)
#: The outside files are left out: they were changed on purpose (each rig now writes the key
#: spelling and unit its dataset's MvCHM loader reads; tests below check their content).
BEFORE = {
    "wildtrack": "2e132187625ec78c28e6d61e32fb1db573ee8e611aaac8fc9e1424e44293c526",
    "multiviewx": "25671d0d2c48a1b3439c86ca6f7682a60019d099b4fe2a3b5c6d7a1e3ee79f6b",
    "ring:5": "597f781939c34ac8313ca40e67edc485b4578ecb99450ac7102fe2a2e076ff89",
}


def _fingerprint(root: Path, rig: str) -> str:
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        k = p.relative_to(root).as_posix()
        if not p.is_file() or k == MARKER or k.startswith(("Image_subsets/", "truth/masks/")):
            continue
        if k.startswith("annotations_positions_outside/"):
            continue
        h.update(f"{k} {hashlib.sha256(_rounded(p.read_text()).encode()).hexdigest()}\n".encode())
    return h.hexdigest()


_FLOAT = re.compile(r"-?\d+\.\d+(?:[eE][-+]?\d+)?")


def _rounded(text: str) -> str:
    """The text with each decimal number at 9 decimal places: the extrinsics are products of
    rotation matrices, whose last bits depend on the BLAS kernel the machine's CPU selects (e.g.
    OPENBLAS_CORETYPE=Prescott vs Haswell: a tvec x of -6.5e-15 vs -1.9e-15), so full-precision
    bytes are not the same everywhere."""
    return _FLOAT.sub(lambda m: f"{float(m.group()):.9f}".replace("-0.000000000", "0.000000000"), text)


@pytest.mark.parametrize("rig", sorted(BEFORE))
def test_uniform_density_writes_the_sets_of_before_byte_for_byte(tmp_path, rig):
    root = tmp_path / "s"
    synth(root, rig=rig, frames=3, people=10, outside=4, scale=0.1, seed=7, density="uniform")
    assert _fingerprint(root, rig) == BEFORE[rig]
    assert "density" not in json.loads((root / MARKER).read_text())["args"]   # the marker of before, too


def test_ring_rigs_default_to_uniform_and_dataset_rigs_to_their_density(tmp_path):
    assert make_rig("ring:5").density == "uniform"
    assert make_rig("wildtrack").density == "wildtrack" and make_rig("multiviewx").density == "multiviewx"
    synth(tmp_path / "r", rig="ring:5", frames=3, people=10, outside=4, scale=0.1, seed=7)
    assert _fingerprint(tmp_path / "r", "ring:5") == BEFORE["ring:5"]
    synth(tmp_path / "w", rig="wildtrack", frames=2, people=5, outside=0, scale=0.1, seed=7)
    assert json.loads((tmp_path / "w" / MARKER).read_text())["args"]["density"] == "wildtrack"


@pytest.fixture(scope="module")
def wildtrack_real():
    from conftest import need_data
    return need_data("wildtrack")


def test_seeded_wildtrack_set_is_seen_by_as_many_cameras_as_the_real_train_split(tmp_path, wildtrack_real):
    """The density is made from the train annotations, so a synthetic Wildtrack set matches the
    train split's views-per-person histogram (measured: TV 0.107). The real test split differs
    from the real train split itself by TV 0.387 (docs/synth.md), so it is no bound here."""
    synth(tmp_path / "d", rig="wildtrack", frames=12, people=20, outside=0, scale=0.1, seed=11)
    train = vh.histogram(vh.real_views(wildtrack_real, "train"), 7)
    assert vh.tv_distance(vh.histogram(vh.synth_views(tmp_path / "d"), 7), train) <= 0.15


def test_density_walks_are_closer_to_the_real_train_histogram_than_uniform_walks(wildtrack_real):
    """Pooled over 8 seeds x 40 frames x 20 people (simulation only; foot points counted as the
    truth's foot_in_image): measured TV to the real train split 0.065 (density) vs 0.111 (uniform)."""
    rig = make_rig("wildtrack")
    train = vh.histogram(vh.real_views(wildtrack_real, "train"), 7)
    tv = {name: vh.tv_distance(vh.histogram(vh.simulated_views(resolve_density(name, rig), 8), 7), train)
          for name in ("wildtrack", "uniform")}
    assert tv["wildtrack"] <= 0.10 and tv["wildtrack"] < tv["uniform"] - 0.03


def _real_views_by_split(root):
    from mvbench.datasets import load_dataset
    from mvbench.views.visibility import ground_points, views_seeing
    ds = load_dataset(root)
    out = {}
    for split in ("train", "test"):
        xy = ds.ground_truth(ds.split(split))[["x", "y"]].to_numpy()
        out[split] = (xy, vh.histogram(views_seeing(ds.cameras, ground_points(xy)), 7))
    return out


def test_the_walk_model_reproduces_the_histogram_of_whichever_split_its_density_is_made_from(wildtrack_real):
    """The generator is faithful to the occupancy it is given: a density made (for this check
    only, never shipped) from the real TEST split's positions gives synthetic people seen by as
    many cameras as the real test people (the target, TV <= 0.15; measured pooled over 8
    seeds: 0.046), and one made from the train split matches the train split (0.065) -- while
    each is far from the other split (the two real splits are TV 0.387 apart)."""
    real = _real_views_by_split(wildtrack_real)
    tv = {}
    for made_from, (xy, _) in real.items():
        h = vh.histogram(vh.simulated_views(vh.density_of_positions(xy, made_from), 8), 7)
        tv[made_from] = {split: vh.tv_distance(h, hist) for split, (_, hist) in real.items()}
    assert tv["test"]["test"] <= 0.15 and tv["train"]["train"] <= 0.15
    assert tv["test"]["train"] > 0.25 and tv["train"]["test"] > 0.25


def test_make_density_split_test_is_recorded_and_synth_warns_and_marks_the_set(tmp_path, wildtrack_real, capsys):
    import make_density
    out = tmp_path / "wt-test.density.json"
    assert make_density.main([str(wildtrack_real), "--split", "test", "--out", str(out)]) == 0
    assert "TEST labels" in capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert doc["use_test_labels"] is True and doc["inputs"]["annotations"]["split"] == "test"
    assert doc["inputs"]["annotations"]["frames"] == [1800, 1995] and doc["positions"] == 952
    assert load_density(out).uses_test_labels and not load_density(shipped_path("wildtrack")).uses_test_labels
    synth(tmp_path / "s", rig="wildtrack", frames=2, people=4, outside=0, scale=0.1, density=str(out))
    assert "TEST split" in capsys.readouterr().err
    assert json.loads((tmp_path / "s" / MARKER).read_text())["args"]["density_uses_test_labels"] is True
    synth(tmp_path / "d", rig="wildtrack", frames=2, people=4, outside=0, scale=0.1)
    assert "TEST" not in capsys.readouterr().err
    assert "density_uses_test_labels" not in json.loads((tmp_path / "d" / MARKER).read_text())["args"]
    # --frames of a gt.txt must lie in the split asked for
    gt = tmp_path / "gt.txt"
    gt.write_text("1800 10 10\n")
    assert make_density.main(["--gt", str(gt), "--dataset", "wildtrack", "--frames", "0:100", "--split", "test",
                              "--out", str(tmp_path / "x.density.json")]) == 2
    assert "only test frames (1800..1995)" in capsys.readouterr().err


def test_people_start_and_stay_where_the_density_is_high():
    from mvbench.synth.people import simulate_people
    rig = make_rig("wildtrack")
    dens = resolve_density("wildtrack", rig).within(rig.grid.extent)
    tr = simulate_people(rig, 30, 20, 0, np.random.default_rng(0), density=dens)
    g = dens.grid
    c = np.clip(np.floor((tr.xy.reshape(-1, 2) - np.asarray(g.origin)) / g.cell).astype(int), 0, [g.nx - 1, g.ny - 1])
    at_people = dens.prob[c[:, 0], c[:, 1]].mean()
    assert at_people > 3 * dens.prob[dens.prob > 0].mean()   # far denser than a uniform walk would find


def test_density_argument_is_checked_like_every_other(tmp_path):
    for bad in ("crowded", 3, "missing.density.json"):
        with pytest.raises(MvbenchError):
            synth(tmp_path / "x", frames=1, people=1, outside=0, scale=0.1, density=bad)
    from mvbench.grid import GroundGrid
    from mvbench.synth.density import Density, save_density
    far = save_density(tmp_path / "far.density.json", Density("far", GroundGrid((100.0, 100.0), 1.0, (4, 4)),
                                                              np.ones((4, 4))), {})
    with pytest.raises(UsageError, match="no mass inside"):   # a map that does not reach the rig's area
        synth(tmp_path / "x", rig="ring:4", frames=1, people=1, outside=0, scale=0.1, density=str(far))
    assert not (tmp_path / "x").exists()


def test_a_density_file_can_be_given_by_path(tmp_path):
    from mvbench.synth.density import Density, save_density
    from mvbench.grid import GroundGrid
    g = GroundGrid((-3.0, -9.0), 1.0, (12, 36), "corner")
    p = np.zeros((12, 36))
    p[:3, :3] = 1.0                                        # everyone in the corner -3..0, -9..-6 m
    f = save_density(tmp_path / "corner.density.json", Density("corner", g, p), {"command": "test"})
    assert (tmp_path / "corner.density.npy").is_file() and load_density(f).prob.sum() == pytest.approx(1)
    synth(tmp_path / "s", rig="wildtrack", frames=1, people=4, outside=0, scale=0.1, density=str(f))
    rows = (tmp_path / "s" / "truth" / "tracks.csv").read_text().splitlines()[1:]
    xy = np.array([[float(r.split(",")[2]), float(r.split(",")[3])] for r in rows])
    assert (xy[:, 0] <= 0.3).all() and (xy[:, 1] <= -5.7).all()
    assert json.loads((tmp_path / "s" / MARKER).read_text())["args"]["density"] == "corner"


@pytest.mark.parametrize("name", ["wildtrack", "multiviewx"])
def test_shipped_densities_record_their_command_and_train_inputs_and_no_machine_path(name):
    path = shipped_path(name)
    text = path.read_text()
    doc = json.loads(text)
    assert doc["command"].startswith("python tools/make/make_density.py ") and "$MVBENCH_DATA/" in doc["command"]
    assert "../shared" not in text and "/work/" not in text and doc["use_test_labels"] is False
    inputs = next(iter(doc["inputs"].values()))
    assert inputs["split"] == "train" and any(len(str(v)) == 64 for v in inputs.values())
    assert inputs["frames"][1] == {"wildtrack": 1795, "multiviewx": 359}[name]
    d = load_density(path)
    assert d.grid.extent == make_rig(name).grid.extent and abs(d.prob.sum() - 1) < 1e-9


# ---- each layout's own outside files -------------------------------------------------------------
def _mvchm_wildtrack_outsiders(path: Path) -> list[tuple[int, float, float]]:
    """A restatement of MvCHM's Wildtrack loader (lib/data/wildtrack.py, load_outside=True): a list
    of {cam_id, outsiders}; skip an outsider whose four box values are -1; world points in cm go
    through the cm-based world-to-grid conversion (x = (X + 300) / 2.5, y = (Y + 900) / 2.5)."""
    out = []
    for cam in json.loads(path.read_text()):
        for o in cam["outsiders"]:
            if all(o[k] == -1 for k in ("xmin", "ymin", "xmax", "ymax")):
                continue
            X, Y, _Z = o["standing_point_world"]
            gx, gy = (X + 300) / 2.5, (Y + 900) / 2.5
            out.append((cam["cam_id"], -3.0 + gx * 0.025, -9.0 + gy * 0.025))   # grid cells -> metres
    return out


def test_wildtrack_rig_writes_all_json_in_cm_that_mvchms_loader_reads(tmp_path):
    root = tmp_path / "w"
    synth(root, rig="wildtrack", frames=3, people=6, outside=8, scale=0.1, seed=2)
    files = sorted((root / "annotations_positions_outside").iterdir())
    assert [p.name for p in files] == ["00000000_all.json", "00000005_all.json", "00000010_all.json"]
    truth = {}
    for r in (root / "truth" / "tracks.csv").read_text().splitlines()[1:]:
        f, i, x, y, inside = r.split(",")[:5]
        truth[(int(f), int(i))] = (float(x), float(y), inside == "1")
    n = 0
    for p in files:
        f = int(p.name[:8])
        recs = json.loads(p.read_text())
        ids = [o["outside_id"] for c in recs for o in c["outsiders"]]
        for (cam, x, y), pid in zip(_mvchm_wildtrack_outsiders(p), ids):
            tx, ty, inside = truth[(f, pid)]
            assert not inside and abs(x - tx) < 1e-6 and abs(y - ty) < 1e-6
            n += 1
    assert n > 0
    from mvbench.datasets import load_dataset
    ds = load_dataset(root)
    assert ds.kind == "wildtrack+" and sum(len(ds.outside(f)) for f in ds.frames) > 0


def test_multiviewx_rig_keeps_outside_json_in_metres(tmp_path):
    root = tmp_path / "m"
    synth(root, rig="multiviewx", frames=2, people=4, outside=6, scale=0.1, seed=2)
    files = sorted(p.name for p in (root / "annotations_positions_outside").iterdir())
    assert files == ["00000_outside.json", "00001_outside.json"]
    o = next(o for c in json.loads((root / "annotations_positions_outside" / files[0]).read_text())
             for o in c["outsiders"])
    assert set(o) == {"outside_id", "2d", "3d", "standing_point_2d", "standing_point_world",
                      "xmin", "ymin", "xmax", "ymax"} and abs(o["3d"][0]) < 40
    assert o["standing_point_world"] == o["3d"] and o["standing_point_2d"] == o["2d"]   # MvCHM's spelling


# ---- the tool ------------------------------------------------------------------------------------
def test_views_histogram_tool_prints_both_histograms_and_the_distance(tmp_path, wildtrack_real, capsys):
    synth(tmp_path / "s", rig="wildtrack", frames=2, people=8, outside=0, scale=0.1, seed=1)
    assert vh.main([str(tmp_path / "s"), "--real", str(wildtrack_real)]) == 0
    out = capsys.readouterr().out
    assert "synthetic" in out and "real test" in out and "TV(synthetic, real test)" in out
    assert vh.main(["--fidelity", "--seeds", "1", "--real", str(wildtrack_real)]) == 0
    out = capsys.readouterr().out
    assert "test split (check only)" in out and "frames 1800..1995" in out and "TV to its own source" in out
