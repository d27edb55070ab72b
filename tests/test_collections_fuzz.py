"""Fuzz the files a collection adds: a sequence's config.json and the split files, with the
seeded mutations of tests/fuzzing.py. Each load must give a dataset (or a collection with its
frames) or raise mvbench's own error, never another exception or a numpy warning; each test
bounds how many mutants were refused, so a reader that silently takes a corrupt file fails it;
through the command line (`mvbench info`), a refused mutant is one line on stderr and exit 2."""
from __future__ import annotations

import json
import os

from fuzzing import KINDS, assert_total, mutants
from gmvdsets import MULTIVIEWX_CONFIG, cli, copy_set, many_sequences

SEED = 20261221
MUTANTS = int(os.environ.get("MVBENCH_FUZZ_MUTANTS", 120))
TOKENS = [b"[", b"]", b"{", b"}", b'"', b",", b":", b"-", b"0", b"NaN", b"Infinity", b"1e999", b"-1", b"null",
          b"true", b'"cm"', b'"unit": "km", ', b"\x00", b"\xff", b"9" * 40, b"[" * 3000]
#: structural tokens, flips to number characters (a file that still parses gets its values checked)
OPTIONS = {"kinds": KINDS, "tokens": TOKENS, "alphabet": b"0123456789-.e ", "edits": (1, 2)}


def test_a_sequence_config_json_survives_mutations(tmp_path):
    from mvbench.datasets import load_dataset

    root = copy_set(tmp_path, "multiviewx", MULTIVIEWX_CONFIG)
    target = root / "config.json"
    data = target.read_bytes()
    assert load_dataset(root).grid.size == 640 * 1000                  # the original loads
    refused = assert_total(lambda p: load_dataset(root), target, data, SEED, MUTANTS, **OPTIONS)
    # an edited digit of num_frames, img_shape or region_size can still describe a loadable rig
    assert MUTANTS // 3 < refused < MUTANTS


def test_the_split_files_survive_mutations(tmp_path):
    from mvbench.datasets.collection import load_collection

    root, _ = many_sequences(tmp_path)
    for name in ("test_datapath.csv", "train_datapath.csv"):
        target = root / name
        data = target.read_bytes()

        def read(p):
            c = load_collection(root)
            return {s: c.split_frames(s) for s in ("train", "test", "all")}
        refused = assert_total(read, target, data, SEED + len(name), MUTANTS // 2, **OPTIONS)
        target.write_bytes(data)
        # a changed ratio or sample count is still a split; a broken row, path or value is not
        assert MUTANTS // 8 < refused < MUTANTS // 2


def test_mvbench_info_refuses_a_mutated_config_in_one_line(tmp_path):
    root = copy_set(tmp_path, "multiviewx", MULTIVIEWX_CONFIG)
    target = root / "config.json"
    data = target.read_bytes()
    codes = []
    for label, blob in mutants(data, SEED + 7, MUTANTS // 4, **OPTIONS):
        target.write_bytes(blob)
        code, _, err = cli("info", root)
        codes.append(code)
        assert code in (0, 2), (label, code, err)
        if code == 2:
            lines = err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("mvbench: ") and "Traceback" not in err, (label, err)
            assert "config.json" in lines[0], (label, err)       # it names the file
    assert 2 in codes and json.loads(data) == MULTIVIEWX_CONFIG


def test_eval_on_a_collection_refuses_a_mutated_prediction_file_in_one_line(tmp_path):
    """A prediction file with a sequence column, mutated: `mvbench eval PRED --root COLLECTION`
    scores it (exit 0) or refuses it in one line naming the file (exit 2)."""
    from mvbench.datasets.collection import load_collection

    root, _ = many_sequences(tmp_path)
    gt = load_collection(root).ground_truth("test")
    pred = tmp_path / "pred.csv"
    rows = [f"{s},{f},{x:.3f},{y:.3f}\n" for s, f, x, y in zip(gt["sequence"], gt["frame"], gt["x"] + 0.05, gt["y"])]
    data = ("sequence,frame,x,y\n" + "".join(rows[:400])).encode()
    pred.write_bytes(data)
    assert cli("eval", pred, "--root", root, "--bootstrap", "0", "--quiet")[0] == 0
    codes = []
    for label, blob in mutants(data, SEED + 11, MUTANTS // 4, **OPTIONS):
        pred.write_bytes(blob)
        code, _, err = cli("eval", pred, "--root", root, "--bootstrap", "0", "--quiet")
        codes.append(code)
        assert code in (0, 2), (label, code, err)
        if code == 2:
            lines = [ln for ln in err.strip().splitlines() if not ln.startswith("mvbench: warning:")]
            assert len(lines) == 1 and lines[0].startswith("mvbench: ") and "Traceback" not in err, (label, err)
            assert "pred.csv" in lines[0], (label, err)              # it names the file
    assert 2 in codes


def test_a_path_too_long_to_look_up_is_not_found_in_a_short_message(tmp_path):
    """A split-file row whose path the operating system cannot even look up (a name too long)
    is 'not found', one line, the path shortened to its ends and its length."""
    root, _ = many_sequences(tmp_path)
    long_path = "DATASETS/scene1/config1/" + "se" * 3000
    (root / "test_datapath.csv").write_text(f"test,{long_path},0,0\n")
    code, _, err = cli("info", root)
    assert code == 2 and err.count("\n") == 1 and "not found" in err and "test_datapath.csv" in err
    assert len(err) < 700 and "characters)" in err
