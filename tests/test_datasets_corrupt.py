"""Corrupt or incomplete dataset folders are refused at load, naming the file and the record:
never a silently different ground truth, never a traceback, never a hang."""
from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import warnings

import pytest

from conftest import need_data
from mvbench.cli import main
from mvbench.datasets import load_dataset
from mvbench.errors import CalibrationError, DataError, MvbenchError

FRAMES = ("00000000.json", "00000005.json", "00000010.json")


def copy_wildtrack(tmp_path, frames=FRAMES):
    """calibrations/ and a few annotation files of the real Wildtrack, copied into tmp_path."""
    src = need_data("wildtrack")
    dst = tmp_path / "wildtrack"
    shutil.copytree(src / "calibrations", dst / "calibrations")
    (dst / "annotations_positions").mkdir(parents=True)
    for f in frames:
        shutil.copy(src / "annotations_positions" / f, dst / "annotations_positions" / f)
    return dst


def set_position_id(root, value, frame="00000005.json", record=2):
    p = root / "annotations_positions" / frame
    recs = json.loads(p.read_text())
    recs[record]["positionID"] = value
    p.write_text(json.dumps(recs))
    return p


def set_intrinsic(root, camera="CVLab2", fx=None, text=None):
    p = root / "calibrations" / "intrinsic_zero" / f"intr_{camera}.xml"
    s = p.read_text()
    if fx is not None:
        s = s.replace("1743.4478759765625" if camera == "CVLab1" else s.split("<data>")[1].split()[0], fx, 1)
    if text is not None:
        s = text
    p.write_text(s)
    return p


def cli_run(*args):
    """(exit status, stderr text, warnings raised) of the console entry point, in process."""
    err = io.StringIO()
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stderr(err), \
            contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("always")
        try:
            main([str(a) for a in args])
            code = 0
        except SystemExit as e:
            code = e.code
    return code, err.getvalue(), caught


def one_line_error(res, *needles):
    code, err, caught = res
    assert code == 2, (code, err)
    assert err.count("\n") == 1 and err.startswith("mvbench: error: "), err
    assert not caught, [str(w.message) for w in caught]
    for n in needles:
        assert n in err, err


def test_the_untouched_copy_loads(tmp_path):
    ds = load_dataset(copy_wildtrack(tmp_path))
    assert ds.frames == [0, 5, 10] and ds.n_views == 7


@pytest.mark.parametrize("value,what", [(691200, "outside the grid"), (10 ** 9, "outside the grid"),
                                        (-1, "outside the grid"), (456826.5, "must be an integer"),
                                        (True, "must be an integer"), ("456826", "must be an integer"),
                                        (None, "must be an integer")])
def test_a_position_id_outside_the_grid_negative_fractional_or_boolean_is_refused_naming_file_and_record(
        tmp_path, value, what):
    root = copy_wildtrack(tmp_path)
    p = set_position_id(root, value)
    with pytest.raises(DataError) as e:
        load_dataset(root)
    assert str(p) in str(e.value) and "record 2" in str(e.value) and what in str(e.value)


def test_a_corrupt_position_id_stops_eval_info_and_mask_instead_of_changing_the_ground_truth(tmp_path):
    root = copy_wildtrack(tmp_path)
    set_position_id(root, 480 * 1440 + 7)
    for args in (["info", root], ["mask", root, "--method", "density", "--dry-run"]):
        one_line_error(cli_run(*args), "00000005.json", "record 2", "positionID")


@pytest.mark.parametrize("fx", ["0.0", "-1743.4", "nan", "inf"])
def test_a_zero_negative_or_non_finite_focal_length_is_refused_by_info_mask_and_check_calib(tmp_path, fx):
    root = copy_wildtrack(tmp_path)
    p = set_intrinsic(root, "CVLab1", fx=fx)
    with pytest.raises(CalibrationError) as e:
        load_dataset(root)
    assert str(p) in str(e.value) and "camera_matrix" in str(e.value)
    for args in (["info", root], ["mask", root, "--method", "coverage", "--dry-run"], ["check-calib", root]):
        one_line_error(cli_run(*args), "intr_CVLab1.xml", "camera_matrix")


@pytest.mark.parametrize("node,value", [("rvec", "nan"), ("tvec", "inf"), ("tvec", "-inf")])
def test_non_finite_extrinsics_are_refused_naming_the_file_and_node(tmp_path, node, value):
    root = copy_wildtrack(tmp_path)
    p = root / "calibrations" / "extrinsic" / "extr_IDIAP2.xml"
    s = p.read_text()
    start = s.index(f"<{node}>") + len(f"<{node}>")
    nums = s[start:s.index(f"</{node}>")].split()
    nums[1] = value
    p.write_text(s[:start] + " " + " ".join(nums) + " " + s[s.index(f"</{node}>"):])
    with pytest.raises(CalibrationError) as e:
        load_dataset(root)
    assert str(p) in str(e.value) and f"<{node}>" in str(e.value)


def test_check_calibration_refuses_python_cameras_with_a_zero_focal_length(tmp_path):
    from mvbench.calib.check import check_calibration
    root = copy_wildtrack(tmp_path)
    ds = load_dataset(root)
    cams = [c.with_(K=c.K * [[0], [1], [1]]) if v == 3 else c for v, c in enumerate(ds.cameras)]
    with pytest.raises(CalibrationError, match="CVLab4: focal lengths"):
        check_calibration(root, cameras=cams)


def test_a_folder_left_by_an_interrupted_synth_is_refused_by_every_loader(tmp_path):
    root = copy_wildtrack(tmp_path)
    (root / ".mvbench_synth.partial").write_text("mvbench synth is writing this folder\n")
    with pytest.raises(DataError, match="incomplete: an interrupted mvbench synth"):
        load_dataset(root)
    for args in (["info", root], ["check-calib", root], ["mask", root, "--method", "margin", "--dry-run"],
                 ["eval", need_data("predictions", "mvdet_wildtrack", "test-demo.txt"), "--root", root,
                  "--dataset", "wildtrack"]):
        res = cli_run(*args)
        one_line_error(res, "incomplete: an interrupted mvbench synth")


def test_the_partial_marker_constant_is_the_one_synth_writes():
    from mvbench.datasets.layout import PARTIAL_MARKER
    from mvbench.synth.scene import PARTIAL
    assert PARTIAL_MARKER == PARTIAL


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_as_an_annotation_or_calibration_file_is_an_error_not_a_hang(tmp_path):
    root = copy_wildtrack(tmp_path)
    ann = root / "annotations_positions" / "00000010.json"
    ann.unlink()
    os.mkfifo(ann)
    with pytest.raises(DataError, match="FIFO"):
        load_dataset(root)
    ann.unlink()
    shutil.copy(need_data("wildtrack") / "annotations_positions" / "00000010.json", ann)
    intr = root / "calibrations" / "intrinsic_zero" / "intr_IDIAP1.xml"
    intr.unlink()
    os.mkfifo(intr)
    with pytest.raises(CalibrationError, match="FIFO"):
        load_dataset(root)


def test_deeply_nested_annotation_json_is_a_data_error_not_a_recursion_error(tmp_path):
    root = copy_wildtrack(tmp_path)
    (root / "annotations_positions" / "00000005.json").write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(DataError, match="00000005.json"):
        load_dataset(root)


def test_kind_lookup_lists_the_valid_names():
    from mvbench.datasets.kinds import KINDS, get_kind, kind_names
    from mvbench.errors import UsageError
    assert kind_names() == ["wildtrack", "wildtrack+", "multiviewx", "multiviewx+"]
    assert get_kind("Wildtrack+").base == "wildtrack" and get_kind("multiviewx").plus is False
    assert KINDS["wildtrack"].test_range == (1800, 1995) and KINDS["multiviewx+"].test_range == (360, 399)
    assert KINDS["wildtrack+"].outside_name(5) == "00000005_all.json" and KINDS["wildtrack+"].outside_unit == 0.01
    assert KINDS["multiviewx+"].outside_name(5) == "00005_outside.json" and KINDS["multiviewx+"].outside_unit == 1.0
    with pytest.raises(UsageError, match="wildtrack, wildtrack\\+, multiviewx, multiviewx\\+"):
        get_kind("kitti")


def test_info_refuses_an_unknown_kind_from_python_as_the_cli_does(tmp_path):
    from mvbench.datasets.info import info
    with pytest.raises(MvbenchError, match="unknown dataset kind"):
        info(copy_wildtrack(tmp_path), kind="kitti")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_among_the_images_or_as_the_roi_file_is_an_error_not_a_hang(tmp_path):
    from mvbench.masks.generate import read_rois
    root = copy_wildtrack(tmp_path)
    (root / "Image_subsets" / "C1").mkdir(parents=True)
    os.mkfifo(root / "Image_subsets" / "C1" / "00000000.png")
    with pytest.raises(DataError, match="FIFO"):
        load_dataset(root)
    roi = tmp_path / "roi.json"
    os.mkfifo(roi)
    with pytest.raises(MvbenchError, match="FIFO"):
        read_rois(roi, [])


def test_calib_from_an_interrupted_synth_folder_is_refused(tmp_path):
    from mvbench.calib.check import check_calibration
    root = copy_wildtrack(tmp_path / "a")
    other = copy_wildtrack(tmp_path / "b")
    (other / ".mvbench_synth.partial").write_text("")
    with pytest.raises(DataError, match="incomplete"):
        check_calibration(root, calib_from=other)
    with pytest.raises(DataError, match="incomplete"):
        check_calibration(root, calib_from=other / "calibrations")


def test_a_missing_dataset_folder_is_named_once_per_place_looked(tmp_path, monkeypatch):
    from mvbench.datasets.layout import find_dataset_root
    from mvbench.errors import DataError

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MVBENCH_DATA", str(tmp_path / "elsewhere"))
    (tmp_path / "elsewhere").mkdir()
    with pytest.raises(DataError) as e:
        find_dataset_root("wildtrack")
    msg = str(e.value)
    looked = msg.split("looked in ", 1)[1].split(" (", 1)[0].split(", ")
    assert len(looked) == len(set(looked)) >= 2, msg
    assert "data/wildtrack" in looked and str(tmp_path / "elsewhere" / "wildtrack") in looked
    assert "\n" not in msg and "MVBENCH_DATA" in msg
