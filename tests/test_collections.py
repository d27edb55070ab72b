"""A GMVD collection (DATASETS/scene*/config*/seq*/ and detect/*/ with train_datapath.csv /
test_datapath.csv) loads as one benchmark: each sequence gives the frames GMVD's rule picks, the
ground truth is one table with a sequence column (metres), `mvbench info` lists it, and every bad
split file is a one-line error naming the file and its line."""
from __future__ import annotations

import json

import pandas as pd
import pytest

from conftest import need_data
from gmvdsets import MULTIVIEWX_CONFIG, WILDTRACK_CONFIG, cli, copy_set, many_sequences
from mvbench.datasets import load_dataset
from mvbench.datasets.collection import gmvd_frames, load_collection
from mvbench.errors import DataError, UsageError

SEQ1, SEQ2 = "DATASETS/scene1/config1/seq1", "DATASETS/scene1/config1/seq2"
DETECT, TEST_SEQ = "detect/gta_scene5", "DATASETS/scene5/config1/seq1"
# the four ways a path may be written: GMVD's own, bare, with ./, with GMVD_DATA/ and no ./
TRAIN_CSV = (f"train,./GMVD_DATA/{SEQ1},1,5\n"
             f"train,{SEQ2},0.5,3\n"
             f"train,GMVD_DATA/{DETECT},1,0\n")
TEST_CSV = (f"test,./GMVD_DATA/{TEST_SEQ},0,100\n"
            f"\n"
            f"test,./{SEQ2},0.5,3\n")

# GMVD's rule by hand (MultiviewX copies are annotated at frames 1..10, Wildtrack's at 0, 5, .., 1995):
EXPECTED = {
    # N 20, sample 5: skip 4, train range(0, 20, 4) = 0 4 8 12 16, annotated: 4 8
    SEQ1: {"train": [4, 8], "test": []},
    # N 12, ratio 0.5, sample 3: skip 4, cut 6; train 0 4 -> 4; test 6 10
    SEQ2: {"train": [4], "test": [6, 10]},
    # N 11, sample 0: skip 1, train 0..10 -> 1..10
    DETECT: {"train": list(range(1, 11)), "test": []},
    # N 2000, ratio 0, sample 100: skip 20, test 0, 20, .., 1980 (all annotated)
    TEST_SEQ: {"train": [], "test": list(range(0, 2000, 20))},
}


def build(tmp_path, train=TRAIN_CSV, test=TEST_CSV, data_dir=False):
    """The small collection (its root is the GMVD_DATA folder itself, or holds it when ``data_dir``)."""
    top = tmp_path / "coll"
    root = top / "GMVD_DATA" if data_dir else top
    copy_set(root, "multiviewx", dict(MULTIVIEWX_CONFIG, num_frames=20), SEQ1)
    copy_set(root, "multiviewx", dict(MULTIVIEWX_CONFIG, num_frames=12), SEQ2)
    copy_set(root, "multiviewx", dict(MULTIVIEWX_CONFIG, num_frames=11), DETECT)
    copy_set(root, "wildtrack", WILDTRACK_CONFIG, TEST_SEQ)
    for name, text in (("train_datapath.csv", train), ("test_datapath.csv", test)):
        if text is not None:
            (top / name).write_text(text)
    return top


@pytest.fixture
def coll(tmp_path):
    return build(tmp_path)


# ---- frames ---------------------------------------------------------------------------------
def test_gmvds_rule_by_hand():
    assert list(gmvd_frames(20, 1, 5, "train")) == [0, 4, 8, 12, 16]
    assert list(gmvd_frames(20, 1, 5, "test")) == []
    assert list(gmvd_frames(12, 0.5, 3, "test")) == [6, 10]
    assert list(gmvd_frames(5, 1, 0, "train")) == [0, 1, 2, 3, 4]
    assert list(gmvd_frames(100, 0.29, 10, "train"))[-1] == 20      # int(0.29 * 100) == 28, as GMVD's int()
    assert list(gmvd_frames(3, 1, 10, "train")) == [0, 1, 2]         # more samples than frames: skip 1


def test_each_sequence_gives_the_frames_of_gmvds_rule(coll):
    c = load_collection(coll)
    assert [s.name for s in c.sequences] == [SEQ1, SEQ2, DETECT, TEST_SEQ]
    for s in c.sequences:
        assert {"train": s.train_frames, "test": s.test_frames} == EXPECTED[s.name], s.name
    assert c.split_frames("train") == {n: e["train"] for n, e in EXPECTED.items() if e["train"]}
    assert c.split_frames("test") == {SEQ2: [6, 10], TEST_SEQ: list(range(0, 2000, 20))}
    assert c.split_frames("all")[SEQ2] == [4, 6, 10]
    s = c.sequence(TEST_SEQ)
    assert (s.scene, s.config, len(s.cameras), s.num_frames) == ("DATASETS/scene5", "config1", 7, 2000)
    assert (c.sequence(DETECT).scene, c.sequence(DETECT).config) == (DETECT, None)


def test_listing_frames_reads_no_annotations(coll):
    c = load_collection(coll)
    c.split_frames("all")
    assert not any("dataset" in s.__dict__ for s in c.sequences)


def test_a_root_that_holds_gmvd_data_reads_gmvds_own_paths(tmp_path):
    own = lambda text: "\n".join(ln.replace(",./", ",").replace(",GMVD_DATA/", ",").replace(",", ",./GMVD_DATA/", 1)
                                  for ln in text.splitlines() if ln) + "\n"
    assert own(TEST_CSV) == f"test,./GMVD_DATA/{TEST_SEQ},0,100\ntest,./GMVD_DATA/{SEQ2},0.5,3\n"
    c = load_collection(build(tmp_path, train=own(TRAIN_CSV), test=own(TEST_CSV), data_dir=True))
    assert [s.name for s in c.sequences] == [SEQ1, SEQ2, DETECT, TEST_SEQ]
    assert all("GMVD_DATA" in str(s.root) for s in c.sequences)
    assert c.split_frames("test")[SEQ2] == [6, 10]


# ---- ground truth ---------------------------------------------------------------------------
def test_ground_truth_is_one_table_with_a_sequence_column_in_metres(coll):
    c = load_collection(coll)
    gt = c.ground_truth("test")
    assert list(gt.columns) == ["sequence", "frame", "x", "y", "id"]
    assert list(dict.fromkeys(gt["sequence"])) == [SEQ2, TEST_SEQ]
    wild = load_dataset(need_data("wildtrack")).ground_truth(list(range(0, 2000, 20)))
    mvx = load_dataset(need_data("multiviewx")).ground_truth([6, 10])
    for name, want in ((TEST_SEQ, wild), (SEQ2, mvx)):
        got = gt[gt["sequence"] == name].drop(columns="sequence").reset_index(drop=True)
        pd.testing.assert_frame_equal(got, want)
    assert len(gt) == len(wild) + len(mvx)
    assert gt.loc[gt["sequence"] == TEST_SEQ, "x"].between(-3, 9).all()            # metres, not cm
    train = c.ground_truth("train")
    assert set(train["sequence"]) == {SEQ1, SEQ2, DETECT}
    assert sorted(set(train.loc[train["sequence"] == SEQ1, "frame"])) == [4, 8]


def test_a_sequences_dataset_has_its_config_grid(coll):
    ds = load_collection(coll).sequence(TEST_SEQ).dataset
    assert ds.config is not None and ds.config.unit == "cm" and ds.grid.cell == 0.025


# ---- mvbench info ---------------------------------------------------------------------------
def test_info_lists_scenes_configs_sequences_cameras_and_frames(coll):
    code, out, err = cli("info", coll)
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0] == f"collection  {coll}"
    assert "scenes      3; configs 2; sequences 4" in lines
    assert "frames      train 13, test 102" in lines
    assert "scene DATASETS/scene1" in lines and "scene detect/gta_scene5" in lines and "  config1" in lines
    row = next(ln for ln in lines if SEQ2 in ln)
    assert row.startswith("    ") and "cameras 6" in row and "num_frames 12" in row and "train 1  test 2" in row
    row = next(ln for ln in lines if TEST_SEQ in ln)
    assert "cameras 7" in row and "train 0  test 100" in row


def test_info_json_of_a_collection(coll):
    code, out, err = cli("info", coll, "--json")
    assert code == 0, err
    s = json.loads(out)
    assert s["collection"] is True and s["frames"] == {"train": 13, "test": 102}
    assert [sc["name"] for sc in s["scenes"]] == ["DATASETS/scene1", DETECT, "DATASETS/scene5"]
    seq2 = next(q for q in s["sequences"] if q["name"] == SEQ2)
    assert seq2["frames"] == {"train": 1, "test": 2} and seq2["rows"]["test"]["line"] == 3


def test_info_split_file_option_names_other_split_files(coll):
    (coll / "train_datapath.csv").rename(coll / "mine.csv")
    (coll / "test_datapath.csv").unlink()
    code, out, err = cli("info", coll, "--split-file", coll / "mine.csv", "--json")
    assert code == 0, err
    assert json.loads(out)["frames"] == {"train": 13, "test": 0}


# ---- errors: one line naming the file (and line) --------------------------------------------
BAD_ROWS = [
    ("missing sequence", f"train,DATASETS/scene9/config1/seq1,1,100\n", "sequence 'DATASETS/scene9/config1/seq1' not found"),
    ("duplicate", f"train,./GMVD_DATA/{SEQ1},1,5\ntrain,{SEQ1},1,5\n", f"sequence {SEQ1} is named twice (lines 2 and 3)"),
    ("three columns", f"train,{SEQ1},1\n", "expected 4 columns (split, path, train_ratio, sample_require), got 3"),
    ("five columns", f"train,{SEQ1},1,5,5\n", "expected 4 columns"),
    ("ratio above 1", f"train,{SEQ1},1.5,5\n", "train_ratio must be a number in 0..1, got '1.5'"),
    ("ratio negative", f"train,{SEQ1},-0.1,5\n", "train_ratio must be a number in 0..1"),
    ("ratio not a number", f"train,{SEQ1},half,5\n", "train_ratio must be a number in 0..1"),
    ("negative sample", f"train,{SEQ1},1,-1\n", "sample_require must be a whole number >= 0, got '-1'"),
    ("fractional sample", f"train,{SEQ1},1,2.5\n", "sample_require must be a whole number"),
    ("unknown split", f"val,{SEQ1},1,5\n", "unknown split 'val' (expected train or test)"),
    ("absolute path", f"train,/{SEQ1},1,5\n", "must be relative to the collection root"),
    ("parent path", f"train,../{SEQ1},1,5\n", "must be relative to the collection root"),
]


@pytest.mark.parametrize("case,train,needle", BAD_ROWS, ids=[c[0] for c in BAD_ROWS])
def test_a_bad_split_row_is_a_one_line_error_naming_the_file_and_line(tmp_path, case, train, needle):
    root = build(tmp_path, train=f"train,{SEQ2},1,5\n" + train)
    where = f"{root / 'train_datapath.csv'}:{train.count(chr(10)) + 1}: "
    with pytest.raises(DataError) as e:
        load_collection(root)
    assert str(e.value).startswith(where) and needle in str(e.value), str(e.value)
    code, out, err = cli("info", root)
    assert code == 2 and out == "" and err.count("\n") == 1 and where in err and needle in err, err


def test_a_collection_without_split_files_says_what_to_add(tmp_path):
    root = build(tmp_path, train=None, test=None)
    with pytest.raises(DataError, match="no split files: add train_datapath.csv and/or test_datapath.csv"):
        load_collection(root)
    code, _, err = cli("info", root)
    assert code == 2 and err.count("\n") == 1 and str(root) in err and "--split-file" in err, err


def test_a_missing_split_file_option_is_an_error(coll):
    code, _, err = cli("info", coll, "--split-file", coll / "nope.csv")
    assert code == 2 and err.count("\n") == 1 and "nope.csv: split file not found" in err, err


def test_the_same_sequence_for_one_split_in_two_files_is_an_error(tmp_path):
    root = build(tmp_path, test=f"train,{SEQ1},1,5\n")
    with pytest.raises(DataError, match=f"test_datapath.csv:1: sequence {SEQ1} is named for train twice"):
        load_collection(root)


def test_a_sequence_without_num_frames_is_an_error_naming_its_config(coll):
    cfg = coll / SEQ1 / "config.json"
    cfg.write_text(json.dumps({k: v for k, v in MULTIVIEWX_CONFIG.items() if k != "num_frames"}))
    c = load_collection(coll)
    with pytest.raises(DataError, match="config.json: num_frames must be a positive integer"):
        c.split_frames("train")
    code, _, err = cli("info", coll)
    assert code == 2 and err.count("\n") == 1 and str(cfg) in err


def test_kind_and_unknown_split_are_usage_errors(coll):
    with pytest.raises(UsageError, match="unknown split 'val'"):
        load_collection(coll).ground_truth("val")
    code, _, err = cli("info", coll, "--kind", "wildtrack")
    assert code == 2 and "--kind applies to one dataset folder" in err


# ---- reading many sequences at once ---------------------------------------------------------
def test_forked_readers_give_what_one_process_reads_and_its_errors(tmp_path, monkeypatch):
    """A collection of PARALLEL_FROM sequences or more is read by forked processes; the truths,
    and the first sequence's error, are what one process reads; ``meanwhile`` runs here, once."""
    import os

    import numpy as np

    from mvbench.datasets import collection as C

    root, seqs = many_sequences(tmp_path)
    c = load_collection(root)
    frames = c.split_frames("all")
    parallel_from = C.PARALLEL_FROM
    assert len(frames) >= parallel_from
    from mvbench.datasets import forked as F
    monkeypatch.setattr(F, "_processors", lambda: 2)              # forked even on a one-core machine
    ran, real = [], C._truth_or_error

    def truth(job):                                              # who read it: a file per process
        (tmp_path / f"read-by-{os.getpid()}").touch()
        return real(job)
    monkeypatch.setattr(C, "_truth_or_error", truth)
    forked = C.read_truths(c, frames, meanwhile=lambda: ran.append(os.getpid()))
    assert ran == [os.getpid()]
    readers = {int(f.name.split("-")[-1]) for f in tmp_path.glob("read-by-*")}
    assert readers - {os.getpid()}                                # forked processes read (this one may too)
    monkeypatch.setattr(C, "_truth_or_error", real)
    monkeypatch.setattr(C, "PARALLEL_FROM", 10 ** 6)
    alone = C.read_truths(c, frames)
    assert list(forked) == list(alone) == list(frames)
    for name in frames:
        a, b = forked[name], alone[name]
        assert a.sha256 == b.sha256 and a.kind == b.kind and len(a.columns["frame"]) > 0
        assert all(np.array_equal(a.columns[k], b.columns[k]) for k in b.columns)
    for s in (seqs[6], seqs[4]):                                 # two bad sequences: the first one's error
        (root / s / "annotations_positions" / "00003.json").write_text('[{"personID": 1}]')
    errors = []
    for parallel in (parallel_from, 10 ** 6):
        monkeypatch.setattr(C, "PARALLEL_FROM", parallel)
        with pytest.raises(DataError) as e:
            C.read_truths(c, frames)
        errors.append(str(e.value))
    assert errors[0] == errors[1] and seqs[4] in errors[0] and "positionID" in errors[0]
