"""Detection file IO: every real layout of ../shared/data/predictions, round trips, bad input."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from mvbench.errors import FormatError, UsageError
from mvbench.evaluation.files.layouts import PRESETS, resolve_layout
from mvbench.evaluation.files.checks import check_area, check_spread
from mvbench.evaluation.files.readers import read_detections, read_raw, to_metres
from mvbench.evaluation.files.writers import write_detections
from mvbench.grid import MULTIVIEWX_GRID, WILDTRACK_GRID

from conftest import need_data

WT_TEST = list(range(1800, 2000, 5))
MVX_TEST = list(range(360, 400))


def _set(df):
    return sorted(zip(df["frame"].tolist(), np.round(df["x"], 6).tolist(), np.round(df["y"], 6).tolist()))


@pytest.fixture(scope="module")
def wt_gt():
    return read_detections(need_data("predictions", "mvdet_wildtrack", "gt-demo.txt"), grid=WILDTRACK_GRID)


# ---- real files (line counts and frame ranges from SOURCES.md) ---------------------------
REAL = [
    ("mvdet_wildtrack/test-demo.txt", "mvdet", WILDTRACK_GRID, 966, (1800, 1995)),
    ("mvdet_wildtrack/gt-demo.txt", "mvdet", WILDTRACK_GRID, 9518, (0, 1995)),
    ("mvdet_multiviewx_early/test.txt", "mvdet", MULTIVIEWX_GRID, 447, (360, 399)),
    ("mvdet_multiviewx_early/gt.txt", "mvdet", MULTIVIEWX_GRID, 15494, (0, 399)),
    ("mvchm_wildtrack/all_res.txt", "mvchm", WILDTRACK_GRID, 940, (1800, 1995)),
    ("mvchm_wildtrack/all_test_gt.txt", "mvchm", WILDTRACK_GRID, 952, (1800, 1995)),
    ("mvaug_wildtrack/model_736_epoch_6_pred_0.txt", "mvaug", WILDTRACK_GRID, 977, (1800, 1995)),
    ("mvaug_wildtrack/model_736_epoch_6_pred_0_gt.txt", "mvaug", WILDTRACK_GRID, 952, (1800, 1995)),
    ("pedtr_mvdetr_fork_wildtrack/run_2023-07-11_07-23-20_best_model.txt", "pedtr", WILDTRACK_GRID, 212, (1800, 1980)),
    ("pedtr_mvdetr_fork_wildtrack/run_2023-07-12_08-09-45_best_model.txt", "pedtr", WILDTRACK_GRID, 188, (1800, 1980)),
    ("mvrpn_wildtrack/gtall.txt", "mvrpn-gt", WILDTRACK_GRID, 952, (1800, 1995)),
] + [(f"mvrpn_wildtrack/all_res_{h}.txt", "mvrpn", WILDTRACK_GRID, n, (1800, 1995)) for h, n in
     [("2f7c3a59", 969), ("4c720dd0", 738), ("8bd8242f", 873), ("c4f122cd", 873), ("a3cbab10", 909),
      ("ca5c015b", 1030), ("f6feb45e", 976)]]


@pytest.mark.parametrize("rel,fmt,grid,lines,frames", REAL, ids=[r[0] for r in REAL])
def test_real_file_reads_with_its_preset(rel, fmt, grid, lines, frames):
    split = WT_TEST if grid is WILDTRACK_GRID else MVX_TEST
    df = read_detections(need_data("predictions", *rel.split("/")), fmt, grid, split_frames=split)
    assert len(df) == lines
    assert (df["frame"].min(), df["frame"].max()) == frames
    assert list(df.columns[:3]) == ["frame", "x", "y"] and df["frame"].dtype == np.int64
    # read right, (nearly) every point is inside the dataset's area
    xy = df[["x", "y"]].to_numpy()
    tol = 0.1 if fmt == "mvaug" else 0.0
    x0, x1, y0, y1 = grid.extent
    assert ((xy[:, 0] >= x0 - tol) & (xy[:, 0] < x1 + tol) & (xy[:, 1] >= y0 - tol) & (xy[:, 1] < y1 + tol)).all()


def test_mvchm_test_gt_is_mvdet_test_gt_with_swapped_columns(wt_gt):
    mv = read_detections(need_data("predictions", "mvchm_wildtrack", "all_test_gt.txt"), "mvchm", WILDTRACK_GRID)
    assert _set(mv) == _set(wt_gt[wt_gt["frame"] >= 1800])


def test_mvrpn_gtall_split_index_is_mvdet_test_gt(wt_gt):
    g = read_detections(need_data("predictions", "mvrpn_wildtrack", "gtall.txt"), "mvrpn-gt", WILDTRACK_GRID,
                        split_frames=WT_TEST)
    assert _set(g) == _set(wt_gt[wt_gt["frame"] >= 1800])


def test_mvaug_preset_maps_20cm_flipped_plane_onto_wildtrack(wt_gt):
    # MVAug's GT comes from projected box bottoms, so it is close to, not equal to, MVDet's GT:
    # each MVAug GT point lies within a 20 cm cell (+ projection error) of one MVDet point
    from scipy.spatial import cKDTree
    g = read_detections(need_data("predictions", "mvaug_wildtrack", "model_736_epoch_6_pred_0_gt.txt"), "mvaug",
                        WILDTRACK_GRID, split_frames=WT_TEST)
    ref = wt_gt[wt_gt["frame"] >= 1800]
    d = []
    for f, grp in g.groupby("frame"):
        r = ref[ref["frame"] == f][["x", "y"]].to_numpy()
        d.append(cKDTree(r).query(grp[["x", "y"]].to_numpy())[0])
    d = np.concatenate(d)
    assert np.median(d) < 0.15 and (d < 0.5).mean() > 0.98


def test_mvaug_preset_refuses_multiviewx():
    p = need_data("predictions", "mvaug_wildtrack", "model_736_epoch_6_pred_0.txt")
    with pytest.raises(UsageError, match="wildtrack"):
        read_detections(p, "mvaug", MULTIVIEWX_GRID, split_frames=MVX_TEST)


def test_swapped_axes_are_an_error_naming_the_fix():
    p = need_data("predictions", "mvchm_wildtrack", "all_res.txt")
    lay = resolve_layout("mvdet", p)
    raw = read_raw(p, lay)
    df = to_metres(raw, lay, WILDTRACK_GRID)
    with pytest.raises(FormatError, match="--axes yx") as e:
        check_area(df, raw, lay, WILDTRACK_GRID)
    assert "all_res.txt" in str(e.value) and "mvchm" in str(e.value)


def test_crlf_copy_reads_the_same(tmp_path):
    src = need_data("predictions", "mvdet_wildtrack", "test-demo.txt")
    crlf = tmp_path / "crlf.txt"
    crlf.write_bytes(src.read_bytes().replace(b"\n", b"\r\n"))
    a = read_detections(src, grid=WILDTRACK_GRID)
    b = read_detections(crlf, grid=WILDTRACK_GRID)
    pd.testing.assert_frame_equal(a, b)


# ---- round trips ---------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", ["csv", "json", "mvdet"])
def test_round_trip(tmp_path, fmt):
    rng = np.random.default_rng(1)
    cells = rng.integers(0, [480, 1440], size=(50, 2))
    xy = WILDTRACK_GRID.cell_to_xy(cells)
    df = pd.DataFrame({"frame": rng.integers(0, 400, 50) * 5, "x": xy[:, 0], "y": xy[:, 1]})
    if fmt != "mvdet":
        df["score"] = rng.random(50)
        df["id"] = np.arange(50, dtype=np.int64)
    p = tmp_path / f"d.{ {'mvdet': 'txt'}.get(fmt, fmt) }"
    write_detections(df, p, fmt, WILDTRACK_GRID)
    back = read_detections(p, "auto", WILDTRACK_GRID)
    assert list(back.columns) == list(df.columns)
    np.testing.assert_array_equal(back["frame"], df["frame"])
    np.testing.assert_allclose(back[["x", "y"]], df[["x", "y"]], atol=1e-12)


def test_write_refuses_to_overwrite(tmp_path):
    p = tmp_path / "d.csv"
    df = pd.DataFrame({"frame": [0], "x": [0.0], "y": [0.0]})
    write_detections(df, p, "csv")
    with pytest.raises(Exception, match="--force"):
        write_detections(df, p, "csv")
    write_detections(df, p, "csv", force=True)


def test_write_mvdet_refuses_off_grid_points(tmp_path):
    df = pd.DataFrame({"frame": [0], "x": [0.01], "y": [0.0]})
    with pytest.raises(UsageError, match="grid"):
        write_detections(df, tmp_path / "d.txt", "mvdet", WILDTRACK_GRID)


# ---- bad input -------------------------------------------------------------------------------
def _w(tmp_path, text, name="d.txt"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_non_numeric_line_names_file_and_line(tmp_path):
    p = _w(tmp_path, "1800 10 20\n1800 11 21\n1800 abc 22\n")
    with pytest.raises(FormatError) as e:
        read_detections(p, grid=WILDTRACK_GRID)
    assert str(e.value).startswith(f"{p}:3:") and "'abc'" in str(e.value)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "NaN"])
def test_nan_and_inf_are_errors_with_line(tmp_path, bad):
    p = _w(tmp_path, f"1800 10 20\n\n1800 {bad} 21\n")
    with pytest.raises(FormatError, match=rf"{p.name}:3: NaN or infinite"):
        read_detections(p, grid=WILDTRACK_GRID)


def test_wrong_column_count(tmp_path):
    with pytest.raises(FormatError, match=r":1: 2 columns"):
        read_detections(_w(tmp_path, "1800 10\n1800 11\n"), grid=WILDTRACK_GRID)
    with pytest.raises(FormatError, match="mvrpn-gt"):
        read_detections(_w(tmp_path, "1800 1 10 20\n"), grid=WILDTRACK_GRID)
    with pytest.raises(FormatError, match=r":2: 4 columns where earlier lines have 3"):
        read_detections(_w(tmp_path, "1800 10 20\n1800 1 10 20\n"), grid=WILDTRACK_GRID)
    with pytest.raises(FormatError, match=r":3: 2 columns where earlier lines have 3"):
        read_detections(_w(tmp_path, "1800 10 20\n1800 10 20\n1800 10\n"), grid=WILDTRACK_GRID)


@pytest.mark.parametrize("frame,what", [("-5", "negative"), ("1800.5", "non-integer")])
def test_bad_frames(tmp_path, frame, what):
    p = _w(tmp_path, f"1800 10 20\n{frame} 10 20\n")
    with pytest.raises(FormatError, match=rf":2: {what} frame"):
        read_detections(p, grid=WILDTRACK_GRID)


def test_empty_file_is_zero_predictions(tmp_path):
    for text in ("", "\n\n", "# nothing\n"):
        df = read_detections(_w(tmp_path, text), grid=WILDTRACK_GRID)
        assert len(df) == 0 and list(df.columns) == ["frame", "x", "y"]


def test_one_line_file_is_one_row(tmp_path):
    df = read_detections(_w(tmp_path, "1800 10 20\n"), grid=WILDTRACK_GRID)
    assert len(df) == 1 and df["x"][0] == pytest.approx(-3 + 0.25)


def test_float_grid_values_are_accepted(tmp_path):
    df = read_detections(_w(tmp_path, "1.8e3 1.0e1 2.05e1\n"), grid=WILDTRACK_GRID)
    assert df["frame"][0] == 1800 and df["y"][0] == pytest.approx(-9 + 0.025 * 20.5)


def test_csv_header_and_values(tmp_path):
    with pytest.raises(FormatError, match="missing y"):
        read_detections(_w(tmp_path, "frame,x\n1,2\n", "a.csv"))
    with pytest.raises(FormatError, match="unknown conf"):
        read_detections(_w(tmp_path, "frame,x,y,conf\n1,2,3,4\n", "a.csv"))
    with pytest.raises(FormatError, match=r"a.csv:3: column x: not a finite number"):
        read_detections(_w(tmp_path, "frame,x,y\n1,2,3\n1,zz,3\n", "a.csv"))
    with pytest.raises(FormatError, match=r"a.csv:2: column y: missing value"):
        read_detections(_w(tmp_path, "frame,x,y\n1,2,\n", "a.csv"))
    with pytest.raises(FormatError, match=r"a.csv:3: negative frame"):
        read_detections(_w(tmp_path, "frame,x,y\n1,2,3\n-1,2,3\n", "a.csv"))
    df = read_detections(_w(tmp_path, "y,frame,x,score\n3.5,7,2.5,0.9\n", "a.csv"))
    assert df.to_dict("records") == [{"frame": 7, "x": 2.5, "y": 3.5, "score": 0.9}]


def test_json_errors(tmp_path):
    with pytest.raises(FormatError, match="invalid JSON"):
        read_detections(_w(tmp_path, "{", "a.json"))
    with pytest.raises(FormatError, match="mvbench_detections"):
        read_detections(_w(tmp_path, "[]", "a.json"))
    doc = {"mvbench_detections": 1, "unit": "m", "columns": {"frame": [1, 2], "x": [0.5], "y": [1, 2]}}
    with pytest.raises(FormatError, match="has 1 values"):
        read_detections(_w(tmp_path, json.dumps(doc), "a.json"))
    doc = {"mvbench_detections": 1, "detections": [{"frame": 3, "x": 1.5, "y": -2.0}]}
    assert read_detections(_w(tmp_path, json.dumps(doc), "a.json")).to_dict("records") == \
        [{"frame": 3, "x": 1.5, "y": -2.0}]


def test_wrong_unit_is_an_error_naming_the_fix(tmp_path):
    rng = np.random.default_rng(0)
    xy = rng.uniform([-3, -9], [9, 27], size=(100, 2))
    p = tmp_path / "m.txt"       # metres written as if they were the field's text format
    p.write_text("".join(f"1800 {a:.3f} {b:.3f}\n" for a, b in xy))
    lay = resolve_layout("mvdet", p)
    raw = read_raw(p, lay)
    with pytest.raises(FormatError, match="--unit m"):
        check_spread(to_metres(raw, lay, WILDTRACK_GRID), raw, lay, WILDTRACK_GRID)
    lay_m = resolve_layout("mvdet", p, unit="m")
    check_spread(to_metres(raw, lay_m, WILDTRACK_GRID), raw, lay_m, WILDTRACK_GRID)   # no error


def test_unknown_format_and_bad_options():
    with pytest.raises(UsageError, match="unknown format"):
        resolve_layout("mvfoo")
    with pytest.raises(UsageError, match="cell=<metres>"):
        resolve_layout("mvdet", unit="furlong")
    assert resolve_layout("mvdet", unit="cell=0.1").unit == 0.1
    assert resolve_layout("shot").name == "mvdet"
    assert set(PRESETS) >= {"mvdet", "mvchm", "mvrpn", "mvrpn-gt", "mvaug", "csv", "json"}


def test_split_index_beyond_split_is_an_error(tmp_path):
    p = _w(tmp_path, "0 10 20\n40 10 20\n")
    with pytest.raises(FormatError, match=r":2: frame index 40 but the split has only 40"):
        read_detections(p, grid=WILDTRACK_GRID, frames="split-index", split_frames=WT_TEST)
    with pytest.raises(UsageError, match="--dataset"):
        read_detections(p, grid=WILDTRACK_GRID, frames="split-index")


# ---- the two fast parsers (numpy when pandas is not loaded, pandas when it is) agree ------------
PARSE_CASES = [b"1 2 3\n4 5 6\n", b"1 2 3\n4 5\n", b"1 2 3\n4 5 6 7\n", b"1 2 x\n", b"1 2 nan\n", b"", b"\n\n",
               b"1e3 2.5 -3\n", b"1 2 3", b"1\t2\t3\r\n", b"-1 -20 3\n", b"1 2-3 4\n", b"1 - 3\n", b"+4 5 6\n",
               b"1 2 3 \n4 5 6\n", b" 1 2 3\n", b"1  2 3\n", b"1 2 3\r\n4 5 6\r\n", b"1 2 3\n\n4 5 6\n",
               # plain decimals (a score column): read from the bytes, exactly as the parsers round them
               b"1 2 0.637\n3 4 0.5\n", b"1.5 -2.25 .5\n", b"5. -0 -0.0\n", b"-.5 7 8\n", b"0.1 2.675 1e-3\n",
               b"123456789012345. .123456789012345 1\n", b"1234567890123456 1 2.5\n", b"1..2 3 4\n", b"1.2.3 4 5\n"]


@pytest.mark.parametrize("data", PARSE_CASES)
def test_numpy_and_pandas_parsers_agree(tmp_path, data):
    from mvbench.evaluation.files.textparse import _parse_fast, _parse_pandas
    p = tmp_path / "t.txt"
    p.write_bytes(data)
    a, b = _parse_fast(data), _parse_pandas(p)
    assert (a is None) == (b is None)
    if a is not None:
        assert a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.parametrize("rel", [r[0] for r in REAL])
def test_numpy_parser_reads_real_files_like_pandas(rel):
    from mvbench.evaluation.files.textparse import _parse_fast, _parse_pandas
    p = need_data("predictions", *rel.split("/"))
    a = _parse_fast(p.read_bytes())
    assert a is not None and np.array_equal(a, _parse_pandas(p))


def test_cli_path_imports_neither_pandas_nor_scipy(tmp_path):
    import subprocess
    import sys
    src = need_data("predictions", "mvdet_wildtrack")
    code = ("import sys\nfrom mvbench.evaluation.run import evaluate_files\n"
            f"r = evaluate_files([{str(src / 'test-demo.txt')!r}], gt={str(src / 'gt-demo.txt')!r}, "
            "dataset='wildtrack', bootstrap=100)\n"
            "assert round(r.methods[0].result.metrics['MODA'], 1) == 88.4\n"
            "assert 'pandas' not in sys.modules and 'scipy' not in sys.modules\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_decimal_fast_path_rounds_as_numpy(monkeypatch):
    """Random plain decimals (up to 15 digits, the point anywhere, signs): the byte-level parser
    gives numpy's correctly rounded floats, bit for bit (signed zeros included)."""
    import warnings

    from mvbench.evaluation.files import textparse
    rng = np.random.default_rng(0)
    toks = []
    for _ in range(20000):
        digits = "".join(rng.choice(list("0123456789"), int(rng.integers(1, 16))))
        k = int(rng.integers(-1, len(digits) + 1))
        t = digits if k < 0 else digits[:k] + "." + digits[k:]
        toks.append(("-" if rng.random() < 0.3 else "") + t)
    data = ("\n".join(" ".join(toks[i:i + 4]) for i in range(0, len(toks), 4)) + "\n").encode()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        want = np.fromstring(data.decode(), dtype=np.float64, sep=" ")
    monkeypatch.setattr(textparse.np, "fromstring", None)        # the byte-level parser itself answers
    got = textparse._parse_fast(data)
    assert got is not None and np.array_equal(got.ravel(), want)
    assert np.array_equal(np.signbit(got.ravel()), np.signbit(want))
