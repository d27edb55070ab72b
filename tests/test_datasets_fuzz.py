"""Fuzz the dataset readers with seeded random mutations of real files (issue 11 item 11).

Annotation JSON, outside-annotation JSON, calibration XML (plain, bare-text Wildtrack, base64
binary MultiviewX) and masks (.mask.json and its .npy) are fed byte flips, insertions,
deletions, duplications and truncations: each read must return a result or raise mvbench's own
error, never another exception. The budget is fixed (MUTANTS per file, one base seed) so the
suite stays fast and reruns exactly; a failure prints the seed and the mutation to replay it.
"""
from __future__ import annotations

import json
import os
import random
import shutil
import warnings
from pathlib import Path

import pytest

from conftest import need_data
from mvbench.errors import MvbenchError

REPO = Path(__file__).resolve().parents[1]
SEED = 20261215
#: per reader; about 4 s for the whole file on a shared 2-core machine (MVBENCH_FUZZ_MUTANTS=5000 for a long run)
MUTANTS = int(os.environ.get("MVBENCH_FUZZ_MUTANTS", 120))
STRUCTURAL = [b"[", b"]", b"{", b"}", b'"', b",", b":", b"<", b">", b"/", b"-", b"e", b"1e999", b"NaN",
              b"\x00", b"\xff", b"[" * 5000, b"<a>" * 3000, b"true", b"null", b"-1", b"9" * 40]


def mutate(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    """One random mutation of ``data`` and a description to replay it."""
    n = len(data)
    op = rng.choice(["flip", "insert", "delete", "duplicate", "truncate", "structural"])
    i = rng.randrange(n) if n else 0
    if op == "flip" and n:
        bit = 1 << rng.randrange(8)
        return data[:i] + bytes([data[i] ^ bit]) + data[i + 1:], f"flip byte {i} bit {bit}"
    if op == "insert":
        ins = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        return data[:i] + ins + data[i:], f"insert {ins!r} at {i}"
    if op == "delete" and n:
        k = rng.randint(1, 16)
        return data[:i] + data[i + k:], f"delete {k} bytes at {i}"
    if op == "duplicate" and n:
        k = rng.randint(1, 64)
        return data[:i] + data[i:i + k] * 2 + data[i + k:], f"duplicate {k} bytes at {i}"
    if op == "structural":
        ins = rng.choice(STRUCTURAL)
        return data[:i] + ins + data[i:], f"insert {ins[:20]!r}... at {i}"
    return data[:i], f"truncate at {i}"


def fuzz(src: Path, target: Path, read, label: str, seed_offset: int, times: int = MUTANTS) -> int:
    """Write ``times`` mutants of ``src`` to ``target`` and ``read(target)`` each; returns how
    many raised mvbench's own error. Any other exception fails with the seed and the mutation."""
    data = src.read_bytes()
    refused = 0
    for k in range(times):
        seed = SEED + 1000 * seed_offset + k
        rng = random.Random(seed)
        mutant, how = mutate(data, rng)
        if rng.random() < 0.3:                       # sometimes a second mutation on top
            mutant, how2 = mutate(mutant, rng)
            how += "; then " + how2
        target.write_bytes(mutant)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)   # numpy warnings must not leak either
                read(target)
        except MvbenchError:
            refused += 1
        except Exception as e:  # noqa: BLE001 - the point of the test
            pytest.fail(f"{label}: seed {seed} ({how}) of {src.name} raised {type(e).__name__}: {e}")
    return refused


def test_annotation_json_reader_survives_mutations(tmp_path):
    from mvbench.datasets.annotations import read_frame
    src = need_data("wildtrack", "annotations_positions", "00000005.json")
    refused = fuzz(src, tmp_path / "00000005.json", lambda p: read_frame(p, 7, 480 * 1440), "annotations", 1)
    assert 0 < refused < MUTANTS


def test_outside_json_reader_survives_mutations(tmp_path):
    from mvbench.datasets.annotations import read_outside
    src = sorted(need_data("multiviewx_plus_demo", "annotations_positions_outside").glob("*.json"))[0]
    fuzz(src, tmp_path / src.name, lambda p: read_outside(p, 6, 1.0), "outside", 2)


@pytest.mark.parametrize("rel,reader", [
    ("wildtrack/calibrations/intrinsic_zero/intr_CVLab1.xml", "intrinsics"),
    ("wildtrack/calibrations/extrinsic/extr_CVLab1.xml", "extrinsics"),
    ("multiviewx_plus_demo/calibrations/extrinsic/extr_Camera5.xml", "extrinsics"),
])
def test_calibration_xml_readers_survive_mutations_plain_bare_and_base64(tmp_path, rel, reader):
    from mvbench.calibration import read_extrinsics, read_intrinsics
    src = need_data(*rel.split("/"))
    read = read_intrinsics if reader == "intrinsics" else (lambda p: read_extrinsics(p, 0.01))
    fuzz(src, tmp_path / src.name, read, rel, 3 + len(rel) % 7, MUTANTS // 2)


def _one_frame_wildtrack(tmp_path) -> Path:
    """tmp/wt: the real Wildtrack calibrations and annotation frame 0 (a small loadable folder)."""
    src = need_data("wildtrack")
    root = tmp_path / "wt"
    shutil.copytree(src / "calibrations", root / "calibrations")
    (root / "annotations_positions").mkdir()
    shutil.copy(src / "annotations_positions" / "00000000.json", root / "annotations_positions")
    return root


def test_a_whole_dataset_load_survives_mutated_calibrations(tmp_path):
    """Through load_dataset (depth sign detection, Camera construction) too."""
    from mvbench.datasets import load_dataset
    root = _one_frame_wildtrack(tmp_path)
    target = root / "calibrations" / "extrinsic" / "extr_CVLab3.xml"
    orig = tmp_path / "extr_CVLab3.xml"
    shutil.copy(target, orig)
    fuzz(orig, target, lambda p: load_dataset(root), "load_dataset", 11, MUTANTS // 4)


def test_mask_readers_survive_mutations_of_the_json_and_the_array(tmp_path):
    from mvbench.masks.maskfile import load_mask
    d = tmp_path / "m"
    d.mkdir()
    for name in ("multiviewx.mask.json", "multiviewx.npy"):
        shutil.copy(REPO / "annotations" / name, tmp_path / name)
        shutil.copy(REPO / "annotations" / name, d / name)
    fuzz(tmp_path / "multiviewx.mask.json", d / "multiviewx.mask.json", load_mask, "mask json", 12)
    shutil.copy(tmp_path / "multiviewx.mask.json", d / "multiviewx.mask.json")
    fuzz(tmp_path / "multiviewx.npy", d / "multiviewx.npy", lambda p: load_mask(d / "multiviewx.mask.json"),
         "mask npy", 13, MUTANTS // 2)
    fuzz(tmp_path / "multiviewx.npy", d / "bare.npy", lambda p: load_mask(p, "0,0,0.1,250,160"), "bare npy", 14,
         MUTANTS // 2)


def test_the_mutator_is_deterministic():
    data = json.dumps([{"a": 1}]).encode()
    assert [mutate(data, random.Random(s)) for s in range(20)] == [mutate(data, random.Random(s)) for s in range(20)]


def test_roi_reader_survives_mutations(tmp_path):
    from mvbench.datasets.layout import load_cameras
    from mvbench.grid import WILDTRACK_GRID
    from mvbench.masks.generate import read_rois
    cams = load_cameras(need_data("wildtrack"), "wildtrack", WILDTRACK_GRID)
    src = need_data("wildtrack", "roi", "mvaug_wildtrack_train.json")
    fuzz(src, tmp_path / src.name, lambda p: read_rois(p, cams), "roi", 15, MUTANTS // 2)


def test_a_whole_dataset_load_survives_a_mutated_synth_marker(tmp_path):
    from mvbench.datasets import load_dataset
    from mvbench.grid import WILDTRACK_GRID
    root = _one_frame_wildtrack(tmp_path)
    orig = tmp_path / "marker.json"
    orig.write_text(json.dumps({"kind": "wildtrack", "grid": WILDTRACK_GRID.to_dict(), "image_size": [1920, 1080],
                                "seed": 0}, indent=2))
    shutil.copy(orig, root / "mvbench_synth.json")
    assert load_dataset(root).synthetic["seed"] == 0
    fuzz(orig, root / "mvbench_synth.json", lambda p: load_dataset(root), "synth marker", 16, MUTANTS // 4)
