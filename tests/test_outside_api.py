"""annotate-outside's Python API checks what its CLI checks, and odd inputs never leak a
traceback or a numpy warning."""
from __future__ import annotations

import ast
import json
import os
import warnings
from pathlib import Path

import pytest

from mvbench.cli import main
from mvbench.datasets import load_dataset
from mvbench.errors import MvbenchError, UsageError
from mvbench.outside.model import OutsideParams
from mvbench.outside.run import annotate_outside
from mvbench.views.detection_files import detections_convert, detections_from_annotations
from mvbench.views.detections2d import write_detections2d
from mvbench.views.oracle import detections_from_annotations as oracle

from fuzzing import assert_total
from test_detections2d_fuzz import OPTIONS, SEED
from test_outside_synth import make_scene

PKG = Path(__file__).resolve().parents[1] / "mvbench"
HEADER = "frame,view,xmin,ymin,xmax,ymax,score\n"


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("scene")
    make_scene(root, frames=2, n_inside=5, n_outside=6, seed=3)
    return root


@pytest.mark.parametrize("kw, what", [
    ({"min_views": 0}, "--min-views"), ({"smooth": -1}, "--smooth"), ({"extent": -1.0}, "--extent"),
    ({"extent": float("nan")}, "--extent"), ({"min_confidence": 1.5}, "--min-confidence"),
    ({"body_radius": -0.1}, "--body-radius"), ({"track_gate": float("inf")}, "--track-gate"),
    ({"min_score": float("nan")}, "--min-score"), ({"det_format": "xml"}, "xml"),
    ({"standing_point": "foot"}, "foot"), ({"frames": "1-"}, "frames"),
])
def test_python_callers_get_the_cli_validation(scene, tmp_path, kw, what):
    det = tmp_path / "d.csv"
    det.write_text(HEADER + "0,0,10,10,50,120,1\n")
    with pytest.raises(UsageError, match=what):
        annotate_outside(scene, det, out=tmp_path / "o", **kw)
    assert not (tmp_path / "o").exists()  # refused before writing anything


def test_outside_params_refuse_impossible_settings():
    for bad in ({"iou": 2}, {"min_views": 0}, {"max_iter": 0}, {"extent": -1}, {"min_height": 3.0},
                {"assoc_tol": float("nan")}, {"min_views": True}):
        with pytest.raises(UsageError):
            OutsideParams(**bad)
    assert OutsideParams(extent=None).extent is None


def test_extent_inf_means_any_distance(scene, tmp_path):
    det = tmp_path / "d.csv"
    det.write_text(HEADER)
    rep = annotate_outside(scene, det, out=tmp_path / "o", extent=float("inf"))
    assert rep["parameters"]["extent"] is None


def test_a_fifo_as_detections_is_an_error_not_a_hang(scene, tmp_path, capsys):
    fifo = tmp_path / "d.csv"
    os.mkfifo(fifo)
    with pytest.raises(SystemExit) as e:
        main(["annotate-outside", str(scene), "--detections", str(fifo), "--out", str(tmp_path / "o")])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "FIFO" in err and len(err.strip().splitlines()) == 1


def test_odd_boxes_leak_no_runtime_warning_and_no_traceback(scene, tmp_path, capsys):
    det = tmp_path / "odd.csv"
    det.write_text(HEADER + "0,0,1e300,1e300,1e301,1e301,1\n0,1,-1e300,-5,1e300,1e300,1\n0,2,10,20,30,1e200,1\n"
                   "0,3,-5000,-9000,-4000,-8000,1\n0,0,1e-300,1e-300,2e-300,2e-300,1e-300\n"
                   "1,0,1e308,1e308,1.7e308,1.7e308,1\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        main(["annotate-outside", str(scene), "--detections", str(det), "--out", str(tmp_path / "o"),
              "--track", "--smooth", "2", "--extent", "inf"])
    out = capsys.readouterr()
    assert "Warning" not in out.err and "Traceback" not in out.err
    assert json.loads((tmp_path / "o" / "mvbench_outside_report.json").read_text())["totals"]["detections"] == 6


def test_detections_from_annotations_returns_its_warning_instead_of_printing(scene, tmp_path, capsys):
    plain = tmp_path / "plain"
    make_scene(plain, frames=1, n_inside=3, n_outside=1, seed=1)
    for p in (plain / "annotations_positions_outside").iterdir():
        p.unlink()
    (plain / "annotations_positions_outside").rmdir()
    s = detections_from_annotations(plain, tmp_path / "d.csv", outside=True)
    assert capsys.readouterr().err == ""
    assert s["warnings"] and "adds nothing" in s["warnings"][0]
    with pytest.raises(MvbenchError):  # the API refuses the same formats as the CLI
        detections_from_annotations(plain, tmp_path / "e.csv", fmt="coco")


def test_detections_convert_takes_the_category_as_typed(scene, tmp_path):
    res = tmp_path / "r.json"
    res.write_text(json.dumps([{"image_id": "C1/00000000.png", "category_id": 1, "bbox": [1, 2, 30, 60]},
                               {"image_id": "C2/00000000.png", "category_id": 2, "bbox": [1, 2, 30, 60]}]))
    assert detections_convert(res, tmp_path / "a.csv", fmt="coco")["boxes"] == 1
    assert detections_convert(res, tmp_path / "b.csv", fmt="coco", category="all")["boxes"] == 2
    assert detections_convert(res, tmp_path / "c.csv", fmt="coco", category=2)["boxes"] == 1
    with pytest.raises(UsageError, match="category"):
        detections_convert(res, tmp_path / "d.csv", fmt="coco", category="people")


# ---- structure: imports and sizes -----------------------------------------------------------
def _modules():
    return sorted((PKG / "outside").glob("*.py")) + sorted((PKG / "views").glob("*.py"))


def test_outside_and_views_never_import_the_baseline():
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not any(n.startswith("mvbench.baseline") for n in names), f"{path.name} imports {names}"


def test_views_standing_imports_torch_only_inside_functions():
    tree = ast.parse((PKG / "views" / "standing.py").read_text())
    top = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert not any("torch" in (getattr(n, "module", None) or "") or any("torch" in a.name for a in n.names)
                   for n in top)


def test_outside_and_views_modules_and_functions_are_short():
    for path in _modules() + [PKG / "commands" / "annotate_outside.py", PKG / "commands" / "detections.py"]:
        text = path.read_text()
        assert text.count("\n") <= 500, f"{path.name} has {text.count(chr(10))} lines"
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                assert n <= 80, f"{path.name}: {node.name} is {n} lines"


def test_a_missing_parent_of_the_output_folder_is_an_error_not_created(scene, tmp_path):
    det = tmp_path / "d.csv"
    det.write_text(HEADER)
    with pytest.raises(UsageError, match="does not exist"):
        annotate_outside(scene, det, out=tmp_path / "typo" / "out")
    with pytest.raises(UsageError, match="does not exist"):
        annotate_outside(scene, det, out=tmp_path / "o", review=tmp_path / "typo" / "rev")
    assert not (tmp_path / "typo").exists() and not (tmp_path / "o").exists()


def test_annotate_outside_survives_seeded_mutations_of_its_detections(scene, tmp_path):
    """Mutated detection files end in a report or an mvbench error: no other exception, no warning.
    One or two edits per mutant, flips half the time to a digit: most are refused by the detection
    reader, a few are still valid boxes and go through the annotation itself (each costs most of
    this test's time, hence the small budget)."""
    det = write_detections2d(tmp_path / "d.csv", oracle(load_dataset(scene), outside=True, jitter=1, false=0.1, seed=2))

    def annotate(path):
        annotate_outside(scene, path, out=tmp_path / "o", force=True, tracking=True, smooth=1)

    n = 30
    refused = assert_total(annotate, det, det.read_bytes(), SEED + 11, n, fail_on=Warning,
                           **dict(OPTIONS, alphabet=b"0123456789", edits=(1, 2)))
    assert n // 2 < refused < n
