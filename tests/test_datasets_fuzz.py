"""Fuzz the dataset readers with seeded random mutations of real files.

Annotation JSON, outside-annotation JSON, calibration XML (plain, bare-text Wildtrack, base64
binary MultiviewX) and masks (.mask.json and its .npy) are fed byte and bit flips, insertions of
structural tokens, deletions, repeated chunks and truncations (``fuzzing.mutants``): each read must
return a result or raise mvbench's own error, never another exception or a numpy warning, and
each test bounds how many mutants were refused, so a reader that silently takes corrupt bytes
fails it. The budget is fixed (MUTANTS per file, one seed per file) so the suite stays fast and
reruns exactly; a failure prints the seed and the mutation to replay it.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from conftest import need_data
from fuzzing import KINDS, assert_total, mutants, replay

REPO = Path(__file__).resolve().parents[1]
SEED = 20261215
#: per reader; about 4 s for the whole file on a shared 2-core machine (MVBENCH_FUZZ_MUTANTS=5000 for a long run)
MUTANTS = int(os.environ.get("MVBENCH_FUZZ_MUTANTS", 120))
STRUCTURAL = [b"[", b"]", b"{", b"}", b'"', b",", b":", b"<", b">", b"/", b"-", b"e", b"1e999", b"NaN",
              b"\x00", b"\xff", b"[" * 5000, b"<a>" * 3000, b"true", b"null", b"-1", b"9" * 40]
#: the mutations of this file: the default kinds and bit flips, the structural tokens, flips to number
#: characters (they keep a file parseable, so its values get checked) and one or two edits per mutant
OPTIONS = {"kinds": KINDS + ("bitflip",), "tokens": STRUCTURAL, "alphabet": b"0123456789-.eE ", "edits": (1, 2)}


def count_refused(read, src: Path, target: Path, seed_offset: int, n: int = MUTANTS) -> int:
    """``n`` mutants of ``src`` written to ``target``, each read with ``read(target)``: how many
    raised mvbench's own error (anything else fails with the seed and the mutation)."""
    return assert_total(read, target, src.read_bytes(), SEED + 1000 * seed_offset, n, **OPTIONS)


def test_annotation_json_reader_survives_mutations(tmp_path):
    from mvbench.datasets.annotations import read_frame
    src = need_data("wildtrack", "annotations_positions", "00000005.json")
    refused = count_refused(lambda p: read_frame(p, 7, 480 * 1440), src, tmp_path / src.name, 1)
    # a flipped digit of a position id or a coordinate is still a valid frame; most edits are not
    assert MUTANTS // 2 < refused < MUTANTS


def test_outside_json_reader_survives_mutations(tmp_path):
    from mvbench.datasets.annotations import read_outside
    src = sorted(need_data("multiviewx_plus_demo", "annotations_positions_outside").glob("*.json"))[0]
    refused = count_refused(lambda p: read_outside(p, 6, 1.0), src, tmp_path / src.name, 2)
    assert MUTANTS // 2 < refused < MUTANTS         # an edited number can still be a valid position


@pytest.mark.parametrize("rel,reader", [
    ("wildtrack/calibrations/intrinsic_zero/intr_CVLab1.xml", "intrinsics"),
    ("wildtrack/calibrations/extrinsic/extr_CVLab1.xml", "extrinsics"),
    ("multiviewx_plus_demo/calibrations/extrinsic/extr_Camera5.xml", "extrinsics"),
])
def test_calibration_xml_readers_survive_mutations_plain_bare_and_base64(tmp_path, rel, reader):
    from mvbench.calibration import read_extrinsics, read_intrinsics
    src = need_data(*rel.split("/"))
    read = read_intrinsics if reader == "intrinsics" else (lambda p: read_extrinsics(p, 0.01))
    n = MUTANTS // 2
    refused = count_refused(read, src, tmp_path / src.name, 3 + len(rel) % 7, n)
    # small strict files, mostly markup: nearly every edit breaks them, though a changed digit (or a
    # changed base64 character) can leave a valid matrix
    assert 0.6 * n < refused < n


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
    n = MUTANTS // 4
    refused = count_refused(lambda p: load_dataset(root), orig, target, 11, n)
    assert 0.4 * n < refused < n                    # some mutants (changed numbers) do reach the cameras


def test_mask_readers_survive_mutations_of_the_json_and_the_array(tmp_path):
    from mvbench.masks.maskfile import load_mask
    d = tmp_path / "m"
    d.mkdir()
    for name in ("multiviewx.mask.json", "multiviewx.npy"):
        shutil.copy(REPO / "annotations" / name, tmp_path / name)
        shutil.copy(REPO / "annotations" / name, d / name)
    refused_json = count_refused(load_mask, tmp_path / "multiviewx.mask.json", d / "multiviewx.mask.json", 12)
    shutil.copy(tmp_path / "multiviewx.mask.json", d / "multiviewx.mask.json")
    n = MUTANTS // 2
    refused_npy = count_refused(lambda p: load_mask(d / "multiviewx.mask.json"), tmp_path / "multiviewx.npy",
                                d / "multiviewx.npy", 13, n)
    refused_bare = count_refused(lambda p: load_mask(p, "0,0,0.1,250,160"), tmp_path / "multiviewx.npy",
                                 d / "bare.npy", 14, n)
    assert MUTANTS // 2 < refused_json < MUTANTS   # edited free text (the command, the inputs) still reads
    # flipped bits of the array's bytes are another mask, and numpy takes bytes past the array's end:
    # accepted; broken headers, deletions and truncations are refused
    assert 0.25 * n < refused_npy < n and 0.15 * n < refused_bare < n


def test_the_mutator_is_deterministic_and_its_labels_replay():
    """The same seed and options give the same mutants, and a label's seed and index give it back."""
    data = json.dumps([{"a": 1, "b": [2.5, "x"]}]).encode()
    first = list(mutants(data, 7, 40, **OPTIONS))
    assert first == list(mutants(data, 7, 40, **OPTIONS)) and first != list(mutants(data, 8, 40, **OPTIONS))
    assert len({blob for _, blob in first}) > 30
    label, blob = first[23]
    assert label.startswith("seed=7 mutant=23 kind=") and replay(data, 7, 23, **OPTIONS) == blob


def test_roi_reader_survives_mutations(tmp_path):
    from mvbench.datasets.layout import load_cameras
    from mvbench.grid import WILDTRACK_GRID
    from mvbench.masks.generate import read_rois
    cams = load_cameras(need_data("wildtrack"), "wildtrack", WILDTRACK_GRID)
    src = need_data("wildtrack", "roi", "mvaug_wildtrack_train.json")
    n = MUTANTS // 2
    refused = count_refused(lambda p: read_rois(p, cams), src, tmp_path / src.name, 15, n)
    assert n // 2 < refused < n                     # an edited vertex coordinate is still a region


def test_a_whole_dataset_load_survives_a_mutated_synth_marker(tmp_path):
    from mvbench.datasets import load_dataset
    from mvbench.grid import WILDTRACK_GRID
    root = _one_frame_wildtrack(tmp_path)
    orig = tmp_path / "marker.json"
    orig.write_text(json.dumps({"kind": "wildtrack", "grid": WILDTRACK_GRID.to_dict(), "image_size": [1920, 1080],
                                "seed": 0}, indent=2))
    shutil.copy(orig, root / "mvbench_synth.json")
    assert load_dataset(root).synthetic["seed"] == 0
    n = MUTANTS // 4
    refused = count_refused(lambda p: load_dataset(root), orig, root / "mvbench_synth.json", 16, n)
    assert 0.3 * n < refused < n                    # whitespace, the index text, an unknown key, an origin still read
