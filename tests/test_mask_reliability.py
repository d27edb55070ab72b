"""Masks: impossible cells and malformed or escaping .mask.json files are clean errors:
no ZeroDivisionError, no 322 GiB allocation, no file outside the mask's folder."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from mvbench.errors import FormatError, UsageError
from mvbench.grid import WILDTRACK_GRID
from mvbench.masks.generate import output_grid
from mvbench.masks.maskfile import load_mask
from test_datasets_corrupt import cli_run, copy_wildtrack, one_line_error

REPO = Path(__file__).resolve().parents[1]


def copy_mask(tmp_path, **changes):
    src = REPO / "annotations" / "wildtrack.mask.json"
    d = tmp_path / "m"
    d.mkdir(exist_ok=True)
    shutil.copy(src.with_name("wildtrack.npy"), d / "wildtrack.npy")
    doc = json.loads(src.read_text())
    for k, v in changes.items():
        if k.startswith("grid_"):
            doc["grid"][k[5:]] = v
        else:
            doc[k] = v
    p = d / "wildtrack.mask.json"
    p.write_text(json.dumps(doc))
    return p


@pytest.mark.parametrize("cell", [0, 0.0, -0.1, float("nan"), float("inf")])
def test_mask_cell_zero_negative_or_non_finite_is_a_usage_error_not_zero_division(cell):
    with pytest.raises(UsageError, match="--cell must be a positive number"):
        output_grid(WILDTRACK_GRID, cell)


def test_mask_cell_too_small_to_fit_is_refused_with_the_size_in_the_message():
    with pytest.raises(UsageError, match=r"4\.32e\+10 cells") as e:
        output_grid(WILDTRACK_GRID, 0.0001)
    assert "--cell" in e.value.hint


@pytest.mark.parametrize("cell,needle", [("0", "--cell must be a positive"), ("0.0001", "cells on the")])
def test_mask_command_refuses_impossible_cells_in_one_line(tmp_path, cell, needle):
    root = copy_wildtrack(tmp_path)
    one_line_error(cli_run("mask", root, "--method", "coverage", "--cell", cell, "--dry-run"), needle)


@pytest.mark.parametrize("cell", [0, -0.1, "0.1", None, float("inf")])
def test_a_mask_json_whose_cell_is_zero_negative_or_not_a_number_is_refused_naming_the_file(tmp_path, cell):
    p = copy_mask(tmp_path, grid_cell=cell)
    with pytest.raises(FormatError) as e:
        load_mask(p)
    assert str(p) in str(e.value) and "cell" in str(e.value)


@pytest.mark.parametrize("origin", [[float("nan"), 0.0], ["a", 0], [0.0], None])
def test_a_mask_json_origin_error_names_the_file(tmp_path, origin):
    p = copy_mask(tmp_path, grid_origin=origin)
    with pytest.raises(FormatError) as e:
        load_mask(p)
    assert str(p) in str(e.value)


def test_a_mask_json_whose_array_path_points_outside_its_folder_is_refused(tmp_path):
    outside = tmp_path / "secret.npy"
    shutil.copy(REPO / "annotations" / "wildtrack.npy", outside)
    for name in ["../secret.npy", str(outside), "sub/../../secret.npy"]:
        p = copy_mask(tmp_path, array=name)
        with pytest.raises(FormatError, match="beside the JSON") as e:
            load_mask(p)
        assert str(p) in str(e.value)


def test_a_mask_array_that_is_a_link_out_of_the_folder_is_refused(tmp_path):
    p = copy_mask(tmp_path)
    outside = tmp_path / "elsewhere.npy"
    shutil.move(p.with_name("wildtrack.npy"), outside)
    os.symlink(outside, p.with_name("wildtrack.npy"))
    with pytest.raises(FormatError, match="beside the JSON"):
        load_mask(p)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_as_a_mask_file_or_array_is_an_error_not_a_hang(tmp_path):
    p = copy_mask(tmp_path)
    npy = p.with_name("wildtrack.npy")
    npy.unlink()
    os.mkfifo(npy)
    with pytest.raises(FormatError, match="FIFO"):
        load_mask(p)
    p.unlink()
    os.mkfifo(p)
    with pytest.raises(FormatError, match="FIFO"):
        load_mask(p)


def test_the_real_masks_still_load():
    for name in ("wildtrack", "multiviewx"):
        m = load_mask(REPO / "annotations" / f"{name}.mask.json")
        assert m.kept_cells > 0


def test_mask_python_api_checks_what_the_cli_checks(tmp_path):
    from mvbench.masks.run import mask
    root = copy_wildtrack(tmp_path)
    with pytest.raises(UsageError, match="--cell"):
        mask(root, ["margin"], cell=0, dry_run=True)
    with pytest.raises(UsageError, match="no mask method"):
        mask(root, (), dry_run=True)
    with pytest.raises(UsageError, match="unknown dataset kind"):
        mask(root, ["margin"], kind="kitti", dry_run=True)
