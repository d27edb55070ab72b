"""Reliability regressions of `mvbench eval`: no traceback, no hang, no silent wrong number, and a weak
method is scorable. Each test is named after what it guards."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from mvbench.cli import main
from mvbench.errors import FormatError, MvbenchError, UsageError

from conftest import need_data


def run(argv, capsys):
    try:
        main([str(a) for a in argv])
        code = 0
    except SystemExit as e:
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def run_sub(argv, timeout=120):
    """`python -m mvbench ...` in a child (a hang fails by the timeout instead of blocking the suite)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    return subprocess.run([sys.executable, "-m", "mvbench", *map(str, argv)], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture(scope="module")
def demo():
    return need_data("predictions", "mvdet_wildtrack")


@pytest.fixture(scope="module")
def wt():
    return need_data("wildtrack")


def _shifted(src, dst, dx=60):
    a = np.loadtxt(src, dtype=np.int64, ndmin=2)
    a[:, 1] += dx
    np.savetxt(dst, a, fmt="%d")
    return dst


def _no_traceback(err):
    assert "Traceback" not in err and "RuntimeWarning" not in err, err


# ---- a weak method against a dataset's GT (pandas 3 has DataFrame.select) -------------------
def test_weak_method_against_dataset_annotations_is_scored_not_a_keyerror(tmp_path, capsys, demo, wt):
    p = _shifted(demo / "test-demo.txt", tmp_path / "shifted.txt")
    code, out, err = run(["eval", p, "--root", wt, "--bootstrap", "0", "--json", tmp_path / "r.json"], capsys)
    assert code == 0, err
    _no_traceback(err)
    doc = json.loads((tmp_path / "r.json").read_text())
    c = doc["methods"][0]["counts"]
    assert c["TP"] < 0.2 * c["N_pred"] and c["N_gt"] == 952


def test_weak_method_found_through_dataset_name_is_scored(tmp_path, capsys, demo, wt, monkeypatch):
    p = _shifted(demo / "test-demo.txt", tmp_path / "shifted.txt")
    monkeypatch.setenv("MVBENCH_DATA", str(wt.parent))
    code, out, err = run(["eval", p, "--dataset", "wildtrack", "--bootstrap", "0", "-q"], capsys)
    assert code == 0, err


def test_swapped_axes_check_against_dataset_annotations_names_the_option(tmp_path, capsys, demo, wt):
    a = np.loadtxt(demo / "test-demo.txt", dtype=np.int64, ndmin=2)
    a = a[(a[:, 1] < 480) & (a[:, 2] < 480)]          # swapped, still inside the area: only GT tells
    np.savetxt(tmp_path / "sw.txt", a[:, [0, 2, 1]], fmt="%d")
    code, out, err = run(["eval", tmp_path / "sw.txt", "--root", wt, "--bootstrap", "0"], capsys)
    _no_traceback(err)
    if code:
        assert code == 2 and "--axes yx" in err


def test_all_zero_mask_is_scored_not_a_keyerror(tmp_path, capsys, demo, wt):
    np.save(tmp_path / "zero.npy", np.zeros((120, 360), np.uint8))
    code, out, err = run(["eval", demo / "test-demo.txt", "--root", wt, "--mask", tmp_path / "zero.npy",
                          "--mask-grid", "mvchm-wildtrack", "--bootstrap", "0", "-q"], capsys)
    assert code == 0, err
    _no_traceback(err)


def test_no_select_duck_typing_in_the_evaluation_package():
    import mvbench.evaluation as ev
    from pathlib import Path
    for f in Path(ev.__file__).parent.glob("*.py"):
        assert 'hasattr(df, "select")' not in f.read_text() and ".select(" not in f.read_text(), f


# ---- outputs ------------------------------------------------------------------------------------
def test_json_dash_writes_the_document_to_stdout_and_no_file_named_dash(tmp_path, capsys, demo, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["eval", demo / "test-demo.txt", "--gt", demo / "gt-demo.txt", "--bootstrap", "0",
                          "--json", "-"], capsys)
    assert code == 0, err
    assert json.loads(out)["methods"][0]["counts"]["TP"] == 904
    assert not (tmp_path / "-").exists()


@pytest.mark.parametrize("opt", ["--csv", "--per-frame"])
def test_csv_and_per_frame_dash_write_to_stdout(tmp_path, capsys, demo, opt, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(["eval", demo / "test-demo.txt", "--gt", demo / "gt-demo.txt", "--bootstrap", "0",
                          opt, "-"], capsys)
    assert code == 0, err
    assert out.splitlines()[0].startswith(("rank,method", "method,frame")) and not (tmp_path / "-").exists()


def test_two_outputs_on_one_path_are_refused_before_anything_is_written(tmp_path, capsys, demo):
    out = tmp_path / "same.txt"
    code, _, err = run(["eval", demo / "test-demo.txt", "--gt", demo / "gt-demo.txt", "--bootstrap", "0",
                        "--json", out, "--csv", out], capsys)
    assert code == 2 and "--json" in err and "--csv" in err
    assert not out.exists()
    code, _, err = run(["eval", demo / "test-demo.txt", "--gt", demo / "gt-demo.txt", "--json", "-", "--csv", "-"],
                       capsys)
    assert code == 2


def test_force_never_replaces_a_fifo(tmp_path, demo):
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)
    r = run_sub(["eval", demo / "test-demo.txt", "--gt", demo / "gt-demo.txt", "--bootstrap", "0",
                 "--json", fifo, "--force"], timeout=60)
    assert r.returncode == 2 and "FIFO" in r.stderr, r.stderr
    assert fifo.is_fifo()


def test_force_never_replaces_a_symlink_not_even_one_to_a_device(tmp_path, capsys, demo):
    link = tmp_path / "null"
    link.symlink_to("/dev/null")                 # the link is refused; /dev/null itself is never opened
    code, _, err = run(["eval", demo / "test-demo.txt", "--gt", demo / "gt-demo.txt", "--bootstrap", "0",
                        "--json", link, "--force"], capsys)
    assert code == 2 and "symbolic link" in err
    assert link.is_symlink()
    target = tmp_path / "target.json"
    target.write_text("keep")
    (tmp_path / "l2").symlink_to(target)
    code, _, err = run(["eval", demo / "test-demo.txt", "--gt", demo / "gt-demo.txt", "--csv", tmp_path / "l2",
                        "--force"], capsys)
    assert code == 2 and target.read_text() == "keep"


def test_output_in_a_missing_folder_is_an_error_not_created(tmp_path, capsys, demo):
    code, _, err = run(["eval", demo / "test-demo.txt", "--gt", demo / "gt-demo.txt",
                        "--json", tmp_path / "nope" / "r.json"], capsys)
    assert code == 2 and "does not exist" in err and not (tmp_path / "nope").exists()


def test_python_callers_get_the_same_output_files(tmp_path, demo):
    from mvbench.evaluation.run import evaluate_files
    evaluate_files([str(demo / "test-demo.txt")], gt=str(demo / "gt-demo.txt"), bootstrap=0,
                   json_out=str(tmp_path / "r.json"), csv_out=str(tmp_path / "r.csv"))
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["command"].startswith("mvbench eval ") and (tmp_path / "r.csv").exists()
    with pytest.raises(MvbenchError, match="exists"):
        evaluate_files([str(demo / "test-demo.txt")], gt=str(demo / "gt-demo.txt"), bootstrap=0,
                       json_out=str(tmp_path / "r.json"))             # exists, no force


# ---- inputs -------------------------------------------------------------------------------------
def test_fifo_as_prediction_input_is_an_error_not_a_hang(tmp_path, demo):
    fifo = tmp_path / "pred.txt"
    os.mkfifo(fifo)
    r = run_sub(["eval", fifo, "--gt", demo / "gt-demo.txt"], timeout=60)
    assert r.returncode == 2 and "FIFO" in r.stderr and "pred.txt" in r.stderr, r.stderr


def test_fifo_as_gt_input_is_an_error_not_a_hang(tmp_path, demo):
    fifo = tmp_path / "gt.txt"
    os.mkfifo(fifo)
    r = run_sub(["eval", demo / "test-demo.txt", "--gt", fifo], timeout=60)
    assert r.returncode == 2 and "FIFO" in r.stderr, r.stderr


def test_fifo_in_a_folder_of_methods_is_an_error_not_a_hang(tmp_path, demo):
    d = tmp_path / "preds"
    d.mkdir()
    (d / "a.txt").write_bytes((demo / "test-demo.txt").read_bytes())
    os.mkfifo(d / "b.txt")
    r = run_sub(["eval", d, "--gt", demo / "gt-demo.txt"], timeout=60)
    assert r.returncode == 2 and "b.txt" in r.stderr, r.stderr


@pytest.mark.parametrize("kind", ["dangling", "looping"])
def test_bad_link_in_a_folder_of_methods_is_an_error_naming_it(tmp_path, capsys, demo, kind):
    d = tmp_path / "preds"
    d.mkdir()
    (d / "a.txt").write_bytes((demo / "test-demo.txt").read_bytes())
    if kind == "dangling":
        (d / "b.txt").symlink_to(tmp_path / "missing.txt")
    else:
        (d / "b.txt").symlink_to(d / "c.txt")
        (d / "c.txt").symlink_to(d / "b.txt")
    code, _, err = run(["eval", d, "--gt", demo / "gt-demo.txt", "--bootstrap", "0"], capsys)
    assert code == 2 and "b.txt" in err and kind[:4] in err, err


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads every file")
def test_unreadable_entry_in_a_folder_of_methods_is_an_error_naming_it(tmp_path, capsys, demo):
    d = tmp_path / "preds"
    d.mkdir()
    (d / "a.txt").write_bytes((demo / "test-demo.txt").read_bytes())
    (d / "b.txt").write_bytes((demo / "test-demo.txt").read_bytes())
    (d / "b.txt").chmod(0)
    code, _, err = run(["eval", d, "--gt", demo / "gt-demo.txt", "--bootstrap", "0"], capsys)
    assert code == 2 and "b.txt" in err


# ---- no traceback ---------------------------------------------------------------------------------
@pytest.mark.parametrize("line", ["1800 1e308 5", "1800 1e300 1e300", "1800 -1e300 1e300"])
@pytest.mark.parametrize("mode", ["strict", "pyeval", "matlab"])
def test_huge_coordinates_do_not_overflow_the_spatial_hash(tmp_path, capsys, demo, line, mode):
    p = tmp_path / "p.txt"
    p.write_bytes((demo / "test-demo.txt").read_bytes() + line.encode() + b"\n")
    code, out, err = run(["eval", p, "--gt", demo / "gt-demo.txt", "--dataset", "wildtrack", "--compat", mode,
                          "--bootstrap", "10", "--json", tmp_path / "r.json", "--no-check"], capsys)
    assert code == 0, err
    _no_traceback(err)
    c = json.loads((tmp_path / "r.json").read_text())["methods"][0]["counts"]
    assert c["TP"] == 904 and c["FP"] == 63          # the one far-off point is one more false positive


def test_huge_coordinates_in_metres_match_nothing_and_each_other_correctly():
    from mvbench.evaluation.matching.strict import candidate_pairs
    gxy = np.array([[1e300, 1e300], [0.0, 0.0], [-1e308, 1e308]])
    pxy = np.array([[1e300, 1e300 + 0.1], [0.1, 0.0], [1e308, 1e308]])
    gi, pj, d = candidate_pairs(np.zeros(3, np.int64), gxy, np.zeros(3, np.int64), pxy, 0.5)
    assert sorted(zip(gi.tolist(), pj.tolist())) == [(0, 0), (1, 1)]


def test_deeply_nested_json_is_a_format_error(tmp_path, capsys):
    p = tmp_path / "deep.json"
    p.write_text("[" * 100_000 + "]" * 100_000)
    from mvbench import read_detections
    with pytest.raises(FormatError, match="nested"):
        read_detections(p)
    code, _, err = run(["eval", p, "--dataset", "wildtrack", "--gt", p], capsys)
    assert code == 2
    _no_traceback(err)


def test_empty_gt_file_with_dataset_is_a_clear_error(tmp_path, capsys, demo):
    (tmp_path / "gt.txt").write_text("")
    code, _, err = run(["eval", demo / "test-demo.txt", "--gt", tmp_path / "gt.txt", "--dataset", "wildtrack"],
                       capsys)
    assert code == 2 and "gt.txt" in err and "no points" in err
    _no_traceback(err)


def test_no_numpy_runtime_warning_from_eval_on_degenerate_inputs(tmp_path, demo, wt):
    from mvbench.evaluation.run import evaluate_files
    (tmp_path / "empty.txt").write_text("")
    (tmp_path / "far.txt").write_text("1800 1e300 1e300\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for mode in ("strict", "pyeval", "matlab"):
            for p in ("empty.txt", "far.txt"):
                evaluate_files([str(tmp_path / p)], gt=str(demo / "gt-demo.txt"), dataset="wildtrack",
                               compat=mode, bootstrap=20, no_check=True, allow_extra_frames=True,
                               mask="default")


# ---- stricter parsers ---------------------------------------------------------------------------
@pytest.mark.parametrize("text", ["1_800 10 20\n", "1800 1_0 20\n"])
def test_underscore_digit_grouping_is_not_a_number(tmp_path, text):
    from mvbench import read_detections
    p = tmp_path / "u.txt"
    p.write_text("1800 10 20\n" + text)
    with pytest.raises(FormatError, match="not a number") as e:
        read_detections(p)
    assert "u.txt" in str(e.value) and ":2" in str(e.value)


def test_underscore_in_csv_is_not_a_number(tmp_path):
    from mvbench import read_detections
    p = tmp_path / "u.csv"
    p.write_text("frame,x,y\n1_800,1.0,2.0\n")
    with pytest.raises(FormatError, match="u.csv"):
        read_detections(p)


@pytest.mark.parametrize("frame", ['"1800"', "true", "[1800]", "{}"])
def test_string_boolean_or_nested_frames_in_json_are_refused_naming_the_record(tmp_path, frame):
    from mvbench import read_detections
    p = tmp_path / "d.json"
    p.write_text('{"mvbench_detections": 1, "columns": {"frame": [1800, %s], "x": [1, 2], "y": [1, 2]}}' % frame)
    with pytest.raises(FormatError, match="record 1") as e:
        read_detections(p)
    assert "d.json" in str(e.value) and "frame" in str(e.value)
    p.write_text('{"mvbench_detections": 1, "detections": [{"frame": %s, "x": 1, "y": 2}]}' % frame)
    with pytest.raises(FormatError, match="record 0"):
        read_detections(p)


def test_boolean_column_in_csv_is_refused(tmp_path):
    from mvbench import read_detections
    p = tmp_path / "b.csv"
    p.write_text("frame,x,y\nTrue,1.0,2.0\nFalse,1.0,2.0\n")
    with pytest.raises(FormatError, match="b.csv"):
        read_detections(p)


@pytest.mark.parametrize("version", ["2", "0", "true", '"1"', "1.0", "null"])
def test_unknown_json_schema_version_is_refused(tmp_path, version):
    from mvbench import read_detections
    p = tmp_path / "v.json"
    p.write_text('{"mvbench_detections": %s, "columns": {"frame": [1800], "x": [1.0], "y": [2.0]}}' % version)
    with pytest.raises(FormatError, match="schema version") as e:
        read_detections(p)
    assert "v.json" in str(e.value)


@pytest.mark.parametrize("frame", ["1e20", "9223372036854775808", "99999999999999999999"])
def test_overflowing_frame_number_is_refused_and_printed_as_written(tmp_path, frame):
    from mvbench import read_detections
    p = tmp_path / "f.txt"
    p.write_text(f"1800 10 20\n{frame} 10 20\n")
    with pytest.raises(FormatError, match="too large") as e:
        read_detections(p)
    msg = str(e.value)
    assert ":2" in msg and "-9223372036854775808" not in msg and str(int(float(frame))) in msg
    assert "out of range" in msg and "0 to 9007199254740991" in msg
    j = tmp_path / "f.json"
    j.write_text('{"mvbench_detections": 1, "columns": {"frame": [%s], "x": [1.0], "y": [2.0]}}' % frame)
    with pytest.raises(FormatError, match="too large"):
        read_detections(j)


def test_integer_too_large_for_a_float_in_json_is_a_format_error(tmp_path):
    from mvbench import read_detections
    p = tmp_path / "big.json"
    p.write_text('{"mvbench_detections": 1, "columns": {"frame": [1800], "x": [1%s], "y": [2.0]}}' % ("0" * 400))
    with pytest.raises(FormatError, match="record 0"):
        read_detections(p)


# ---- one BEV plot, the API is the CLI ----------------------------------------------------
def test_one_bev_plot_the_demo_draws_with_evaluations_plot_frame():
    import inspect

    from mvbench.demo import pipeline
    src = inspect.getsource(pipeline.plot_bev)
    assert "plot_frame(" in src and "scatter" not in src and "savefig" not in src
    assert "mkdir" not in inspect.getsource(pipeline) and ".write_bytes(" not in inspect.getsource(pipeline)


def test_python_call_records_the_same_command_line_as_the_cli(tmp_path, capsys, demo):
    from mvbench.evaluation.run import evaluate_files
    args = [str(demo / "test-demo.txt"), "--gt", str(demo / "gt-demo.txt"), "--radius", "0.7", "--sweep",
            "0.2:0.6:0.2", "--origin", "0,0", "--unit", "grid", "--no-check", "--bootstrap", "0"]
    code, out, err = run(["eval", *args, "--json", tmp_path / "cli.json"], capsys)
    assert code == 0, err
    evaluate_files([args[0]], gt=args[2], radius=0.7, sweep="0.2:0.6:0.2", origin="0,0", unit="grid",
                   no_check=True, bootstrap=0, json_out=str(tmp_path / "api.json"))
    assert (tmp_path / "cli.json").read_bytes() == (tmp_path / "api.json").read_bytes()


def test_bootstrap_draws_do_not_depend_on_the_chunk_size(monkeypatch):
    from mvbench.evaluation import statistics as st
    rng = np.random.default_rng(3)
    counts = [rng.integers(0, 5, (333, 5)).astype(float)]
    a = st.paired_bootstrap(counts, 200, seed=1, block=2)
    monkeypatch.setattr(st, "CHUNK_CELLS", 333 * 7)          # chunks of 7 resamples instead of 64
    b = st.paired_bootstrap(counts, 200, seed=1, block=2)
    for k in a[0]:
        assert np.array_equal(a[0][k], b[0][k], equal_nan=True)
