"""Per-view 2D detection files and the annotation oracle (mvbench.views.detections2d)."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from mvbench.cli import main
from mvbench.datasets import load_dataset
from mvbench.views.detections2d import (COLUMNS, box_iou, detections_from_annotations, frame_view_from_name,
                                  read_detections2d, write_detections2d)
from mvbench.errors import FormatError, OutputExistsError, UsageError

from conftest import need_data


def table(rows):
    return pd.DataFrame(rows, columns=list(COLUMNS))


ROWS = [(5, 1, 10.5, 20.25, 30.0, 80.125, 0.9), (0, 0, 1, 2, 3, 4, 1.0), (5, 0, 100, 200, 150.5, 330, 0.3333)]


# ---- files -----------------------------------------------------------------------------------
def test_csv_has_the_documented_header_and_round_trips(tmp_path):
    p = write_detections2d(tmp_path / "d.csv", table(ROWS))
    assert p.read_text().splitlines()[0] == "frame,view,xmin,ymin,xmax,ymax,score"
    back = read_detections2d(p)
    assert list(back.columns) == list(COLUMNS)
    want = table(ROWS).sort_values(["frame", "view"], kind="mergesort").reset_index(drop=True)
    np.testing.assert_allclose(back.to_numpy(float), want.to_numpy(float))
    assert back["frame"].dtype == np.int64 and back["view"].dtype == np.int64


def test_json_round_trips_and_equals_csv(tmp_path):
    a = read_detections2d(write_detections2d(tmp_path / "d.json", table(ROWS)))
    b = read_detections2d(write_detections2d(tmp_path / "d.csv", table(ROWS)))
    pd.testing.assert_frame_equal(a, b)
    assert json.loads((tmp_path / "d.json").read_text())["format"] == "mvbench-detections2d"


def test_bare_json_list_is_read_and_score_defaults_to_one(tmp_path):
    p = tmp_path / "d.json"
    p.write_text(json.dumps([{"frame": 3, "view": 2, "xmin": 1, "ymin": 2, "xmax": 5, "ymax": 9}]))
    d = read_detections2d(p)
    assert d.iloc[0].tolist() == [3, 2, 1, 2, 5, 9, 1.0]


def test_same_table_gives_byte_identical_files(tmp_path):
    write_detections2d(tmp_path / "a.csv", table(ROWS))
    write_detections2d(tmp_path / "b.csv", table(ROWS[::-1][::-1]))
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


def test_write_refuses_to_overwrite_without_force(tmp_path):
    p = write_detections2d(tmp_path / "d.csv", table(ROWS))
    before = p.read_bytes()
    with pytest.raises(OutputExistsError):
        write_detections2d(p, table(ROWS[:1]))
    assert p.read_bytes() == before
    write_detections2d(p, table(ROWS[:1]), force=True)
    assert len(read_detections2d(p)) == 1


@pytest.mark.parametrize("text, line, what", [
    ("frame,view,xmin,ymin,xmax\n0,0,1,2,3\n", 1, "missing score"),
    ("frame,view,xmin,ymin,xmax,ymax,score\n0,0,1,2,3,4,1\n0,0,1,x,3,4,1\n", 3, "finite numbers"),
    ("frame,view,xmin,ymin,xmax,ymax,score\n0,0,1,2,3,4,1\n0,0.5,1,2,3,4,1\n", 3, "integer"),
    ("frame,view,xmin,ymin,xmax,ymax,score\n0,0,5,2,3,4,1\n", 2, "xmax > xmin"),
    ("frame,view,xmin,ymin,xmax,ymax,score\n0,0,1,2,3,4\n", 2, "fields"),
    ("frame,view,xmin,ymin,xmax,ymax,score\n0,9,1,2,3,4,1\n", 2, "0..5"),
])
def test_bad_csv_names_the_file_and_line(tmp_path, text, line, what):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(FormatError) as e:
        read_detections2d(p, n_views=6)
    assert f"bad.csv:{line}" in str(e.value) and what.split()[-1] in str(e.value)


def test_coco_results_with_a_csv_mapping(tmp_path):
    res = [{"image_id": 7, "category_id": 1, "bbox": [10, 20, 30, 60], "score": 0.8},
           {"image_id": 8, "category_id": 1, "bbox": [1, 2, 3, 4], "score": 0.5},
           {"image_id": 7, "category_id": 3, "bbox": [0, 0, 9, 9], "score": 0.9}]
    (tmp_path / "r.json").write_text(json.dumps(res))
    (tmp_path / "m.csv").write_text("image_id,frame,view\n7,15,2\n8,20,0\n")
    d = read_detections2d(tmp_path / "r.json", mapping=tmp_path / "m.csv")
    assert d.to_numpy(float).tolist() == [[15, 2, 10, 20, 40, 80, 0.8], [20, 0, 1, 2, 4, 6, 0.5]]
    assert len(read_detections2d(tmp_path / "r.json", mapping=tmp_path / "m.csv", category=None)) == 3


def test_coco_dataset_json_maps_file_names(tmp_path):
    data = {"images": [{"id": 1, "file_name": "Image_subsets/C3/00000005.png"}, {"id": 2, "file_name": "C1/0009.jpg"}],
            "annotations": [{"image_id": 1, "category_id": 1, "bbox": [0, 0, 10, 20]},
                            {"image_id": 2, "category_id": 1, "bbox": [5, 5, 10, 20], "score": 0.4}]}
    (tmp_path / "coco.json").write_text(json.dumps(data))
    d = read_detections2d(tmp_path / "coco.json", image_offset=-1)
    assert d[["frame", "view"]].to_numpy().tolist() == [[6, 2], [10, 0]]


def test_coco_without_mapping_fails_loudly(tmp_path):
    (tmp_path / "r.json").write_text(json.dumps([{"image_id": 7, "bbox": [0, 0, 1, 1]}]))
    with pytest.raises(FormatError, match="image_id 7"):
        read_detections2d(tmp_path / "r.json")


def test_frame_view_from_name():
    assert frame_view_from_name("Image_subsets/C7/00001995.png") == (1995, 6)
    assert frame_view_from_name(r"x\C2\0003.jpg", image_offset=-1) == (4, 1)
    assert frame_view_from_name("foo.png") is None


def test_box_iou():
    a = np.array([[0, 0, 10, 10]])
    b = np.array([[0, 0, 10, 10], [5, 0, 15, 10], [20, 20, 30, 30]])
    np.testing.assert_allclose(box_iou(a, b), [[1.0, 50 / 150, 0.0]])


# ---- the oracle ------------------------------------------------------------------------------
def test_oracle_returns_every_annotated_box_clipped_to_the_image(mvx_plus):
    d = detections_from_annotations(mvx_plus, with_source=True)
    n = sum(int((~np.isnan(mvx_plus.annotations(f).boxes[:, :, 0])).sum()) for f in mvx_plus.frames)
    assert len(d) == n and set(d["source"]) == {"inside"}
    w, h = mvx_plus.cameras[0].image_size
    assert d["xmin"].min() >= 0 and d["xmax"].max() <= w and d["ymax"].max() <= h
    # unclipped boxes come back exactly
    a = mvx_plus.annotations(0)
    i, v = np.argwhere(~np.isnan(a.boxes[:, :, 0]) & (a.boxes[:, :, 0] > 0) & (a.boxes[:, :, 2] < w)
                       & (a.boxes[:, :, 3] < h))[0]
    rows = d[(d.frame == 0) & (d.view == v) & (d.person == a.ids[i])]
    np.testing.assert_allclose(rows[["xmin", "ymin", "xmax", "ymax"]].to_numpy()[0], a.boxes[i, v])


def test_oracle_outside_adds_the_outside_boxes(mvx_plus):
    d = detections_from_annotations(mvx_plus, outside=True, with_source=True)
    n_out = sum(sum(b is not None for b in o.boxes) for f in mvx_plus.frames for o in mvx_plus.outside(f))
    assert (d["source"] == "outside").sum() == n_out > 0


def test_oracle_noise_is_seeded_and_per_frame(wildtrack):
    frames = wildtrack.frames[:6]
    a = detections_from_annotations(wildtrack, frames, jitter=2, miss=0.1, false=0.05, seed=4)
    b = detections_from_annotations(wildtrack, frames, jitter=2, miss=0.1, false=0.05, seed=4)
    c = detections_from_annotations(wildtrack, frames, jitter=2, miss=0.1, false=0.05, seed=5)
    pd.testing.assert_frame_equal(a, b)
    assert not a.equals(c)
    one = detections_from_annotations(wildtrack, frames[3:4], jitter=2, miss=0.1, false=0.05, seed=4)
    pd.testing.assert_frame_equal(one, a[a.frame == frames[3]].reset_index(drop=True))


def test_oracle_noise_rates_match_the_model(wildtrack):
    frames = wildtrack.frames[::4]
    clean = detections_from_annotations(wildtrack, frames, with_source=True)
    miss = detections_from_annotations(wildtrack, frames, miss=0.2, seed=1, with_source=True)
    false = detections_from_annotations(wildtrack, frames, false=0.1, seed=1, with_source=True)
    assert abs(1 - len(miss) / len(clean) - 0.2) < 0.02
    assert abs((false["source"] == "false").sum() / len(clean) - 0.1) < 0.02
    assert (false["source"] != "false").sum() == len(clean)
    jit = detections_from_annotations(wildtrack, frames, jitter=3.0, seed=1, with_source=True)
    w, h = wildtrack.cameras[0].image_size
    m = clean.merge(jit, on=["frame", "view", "person"], suffixes=("", "_j"))
    assert len(m) >= 0.99 * len(clean)  # only boxes squeezed to nothing at the image border go
    inner = (m.xmin > 10) & (m.xmax < w - 10) & (m.ymin > 10) & (m.ymax < h - 10)
    box = ["xmin", "ymin", "xmax", "ymax"]
    d = m.loc[inner, [c + "_j" for c in box]].to_numpy() - m.loc[inner, box].to_numpy()
    assert abs(d.std() - 3.0) < 0.2 and abs(d.mean()) < 0.1


def test_oracle_rejects_bad_noise(wildtrack):
    with pytest.raises(UsageError):
        detections_from_annotations(wildtrack, wildtrack.frames[:1], miss=1.5)
    with pytest.raises(UsageError):
        detections_from_annotations(wildtrack, wildtrack.frames[:1], jitter=-1)


# ---- CLI -------------------------------------------------------------------------------------
def test_cli_from_annotations_then_convert(tmp_path, capsys):
    root = need_data("multiviewx_plus_demo")
    out = tmp_path / "d.csv"
    main(["detections", "from-annotations", str(root), "--out", str(out), "--outside", "--jitter", "1", "--seed", "3"])
    assert "wrote" in capsys.readouterr().out
    d = read_detections2d(out)
    ds = load_dataset(root)
    ref = detections_from_annotations(ds, outside=True, jitter=1, seed=3)
    np.testing.assert_allclose(d.to_numpy(float), ref.to_numpy(float), atol=1e-4)
    with pytest.raises(SystemExit) as e:
        main(["detections", "from-annotations", str(root), "--out", str(out)])
    assert e.value.code == 2
    main(["detections", "convert", str(out), "--out", str(tmp_path / "d.json")])
    pd.testing.assert_frame_equal(read_detections2d(tmp_path / "d.json"), d)


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 5000), st.integers(0, 6), st.floats(-50, 3000), st.floats(-50, 3000),
                          st.floats(0.01, 500), st.floats(0.01, 500), st.floats(-10, 10)), max_size=30))
def test_csv_and_json_round_trip_any_table(tmp_path_factory, rows):
    df = table([(f, v, x, y, x + w, y + h, s) for f, v, x, y, w, h, s in rows]) if rows else table([])
    d = tmp_path_factory.mktemp("rt")
    a = read_detections2d(write_detections2d(d / "a.csv", df))
    b = read_detections2d(write_detections2d(d / "a.json", df))
    want = df.sort_values(["frame", "view"], kind="mergesort").reset_index(drop=True)
    assert len(a) == len(b) == len(df)
    np.testing.assert_allclose(a.to_numpy(float), want.to_numpy(float), atol=6e-5)
    np.testing.assert_allclose(b.to_numpy(float), a.to_numpy(float))


# ---- reliability ----------------------------------------------------------------------
def test_a_fifo_as_detections_or_mapping_is_an_error_not_a_hang(tmp_path):
    import os
    fifo = tmp_path / "d.csv"
    os.mkfifo(fifo)
    with pytest.raises(UsageError, match="FIFO"):
        read_detections2d(fifo)
    (tmp_path / "r.json").write_text(json.dumps([{"image_id": 7, "bbox": [0, 0, 1, 1]}]))
    os.mkfifo(tmp_path / "m.csv")
    with pytest.raises(UsageError, match="FIFO"):
        read_detections2d(tmp_path / "r.json", mapping=tmp_path / "m.csv")


@pytest.mark.parametrize("value", [True, "5", None, [1]])
def test_2d_json_numbers_must_be_numbers(tmp_path, value):
    p = tmp_path / "d.json"
    p.write_text(json.dumps({"format": "mvbench-detections2d", "version": 1, "detections": [
        {"frame": value, "view": 0, "xmin": 1, "ymin": 2, "xmax": 3, "ymax": 4, "score": 1}]}))
    with pytest.raises(FormatError, match="detection 0"):
        read_detections2d(p)


def test_2d_json_unknown_version_is_refused(tmp_path):
    p = tmp_path / "d.json"
    p.write_text(json.dumps({"format": "mvbench-detections2d", "version": 2, "detections": []}))
    with pytest.raises(FormatError, match="version 2"):
        read_detections2d(p)


def test_2d_frame_that_overflows_is_refused_with_its_line(tmp_path):
    p = tmp_path / "d.csv"
    p.write_text("frame,view,xmin,ymin,xmax,ymax,score\n0,0,1,2,3,4,1\n1e20,0,1,2,3,4,1\n")
    with pytest.raises(FormatError, match=r"d.csv:3.*frame must be <="):
        read_detections2d(p)


def test_deeply_nested_2d_json_is_a_format_error(tmp_path):
    p = tmp_path / "d.json"
    p.write_text("[" * 100000 + "]" * 100000)
    with pytest.raises(FormatError, match="nested"):
        read_detections2d(p)


def test_coco_bbox_and_category_must_be_numbers(tmp_path):
    for item in ({"image_id": "C1/0.png", "bbox": ["1", 2, 3, 4]}, {"image_id": "C1/0.png", "bbox": [1, 2, 3]},
                 {"image_id": [1], "bbox": [1, 2, 3, 4]}, {"image_id": "C1/0.png", "category_id": "x", "bbox": [1, 2, 3, 4]},
                 {"image_id": "C1/0.png", "bbox": [1, 2, 3, 4], "score": "high"}):
        (tmp_path / "r.json").write_text(json.dumps([item]))
        with pytest.raises(FormatError, match="detection 0"):
            read_detections2d(tmp_path / "r.json", fmt="coco")


def test_reader_options_are_checked_for_python_callers(tmp_path):
    p = write_detections2d(tmp_path / "d.csv", table(ROWS))
    for kw in ({"min_score": "high"}, {"min_score": float("nan")}, {"image_offset": "1"}, {"category": 1.5},
               {"fmt": "xml"}):
        with pytest.raises(UsageError):
            read_detections2d(p, **kw)


def test_dash_writes_the_detections_to_stdout_and_the_summary_to_stderr(tmp_path, capsys, monkeypatch):
    src = write_detections2d(tmp_path / "d.csv", table(ROWS))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "-").write_text("not me")  # a file named '-' is neither read nor replaced
    main(["detections", "convert", str(src), "--out", "-"])
    out = capsys.readouterr()
    assert out.out.splitlines()[0] == ",".join(COLUMNS) and len(out.out.splitlines()) == 1 + len(ROWS)
    assert "wrote 3 boxes" in out.err
    assert (tmp_path / "-").read_text() == "not me"
