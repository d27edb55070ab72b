"""Absurd sizes are refused early and cheaply, and messages say what is wrong in plain words:
one-line errors (exit 2), nothing written."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from clirun import run
from mvbench.errors import FormatError, MvbenchError, UsageError, plain_numbers
from mvbench.evaluation.files.readers import read_detections
from mvbench.fileio import MAX_LINE_BYTES
from mvbench.views.detections2d import read_detections2d


def _cli(argv, capsys):
    code = run(argv)
    err = capsys.readouterr().err.strip()
    return code, err


@pytest.fixture
def gt_txt(tmp_path):
    p = tmp_path / "gt.txt"
    p.write_text("0 10 10\n5 20 20\n")
    return p


# ---- sizes: a line longer than any table row is refused before it is split ----------------------
@pytest.mark.parametrize("name, text, line", [
    ("one_line.txt", " ".join(["1"] * 1_000_000) + "\n", 1),                    # 2 MB, one line
    ("second.txt", "0 1 2\n" + " ".join(["1.5"] * 300_000) + "\n", 2),
    ("wide_row.csv", "frame,x,y\n" + ",".join(["1"] * 300_000) + "\n", 2),      # a 300 000-field row
    ("wide_header.csv", ",".join(["frame"] * 300_000) + "\n1,2,3\n", 1),
])
def test_a_line_longer_than_a_table_row_is_refused_naming_file_and_line(tmp_path, name, text, line):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(FormatError) as e:
        read_detections(p)
    assert e.value.path == str(p) and e.value.line == line
    assert f"longer than the {MAX_LINE_BYTES} bytes" in str(e.value)


def test_long_lines_are_refused_by_the_cli_for_predictions_gt_and_2d_boxes(tmp_path, gt_txt, capsys):
    big = tmp_path / "big.txt"
    big.write_text(" ".join(["7"] * 1_000_000))
    for argv in (["eval", big, "--gt", gt_txt], ["eval", gt_txt, "--gt", big]):
        code, err = _cli(argv, capsys)
        assert code == 2 and err.count("\n") == 0 and f"{big}:1: line of" in err
    boxes = tmp_path / "boxes.csv"
    boxes.write_text("frame,view,xmin,ymin,xmax,ymax,score\n" + ",".join(["1"] * 100_000) + "\n")
    with pytest.raises(FormatError, match="line of"):
        read_detections2d(boxes)
    out = tmp_path / "out.csv"
    code, err = _cli(["detections", "convert", boxes, "--out", out], capsys)
    assert code == 2 and f"{boxes}:2: line of" in err and not out.exists()


def test_rows_just_under_the_limit_still_read(tmp_path):
    p = tmp_path / "ok.txt"
    p.write_text("# " + "c" * (MAX_LINE_BYTES - 2) + "\n0 1 2\n5 3 4\n")
    assert len(read_detections(p)) == 2


def test_a_csv_row_with_more_fields_than_the_header_is_an_error_not_shifted_columns(tmp_path):
    p = tmp_path / "shifted.csv"
    p.write_text("frame,x,y\n1,2,3,4,5\n")             # pandas would read frame=3, x=4, y=5
    with pytest.raises(FormatError) as e:
        read_detections(p)
    assert e.value.line == 2 and "5 fields where the header has 3" in str(e.value)
    trailing = tmp_path / "trailing.csv"                  # a trailing comma loses nothing
    trailing.write_text("frame,x,y\n1,2,3,\n4,5,6,\n")
    df = read_detections(trailing)
    assert df["frame"].tolist() == [1, 4] and df["x"].tolist() == [2.0, 5.0] and df["y"].tolist() == [3.0, 6.0]


# ---- messages: the option, format or range that is wrong, by its name --------------------------
def test_unknown_at_format_of_an_existing_file_is_named_with_the_known_ones(gt_txt, capsys):
    code, err = _cli(["eval", f"{gt_txt}@nosuch", "--gt", gt_txt], capsys)
    assert code == 2 and "unknown format 'nosuch'" in err and "known formats: auto, mvdet" in err
    assert "not found" not in err
    code, err = _cli(["eval", f"{gt_txt.parent / 'missing.txt'}@nosuch", "--gt", gt_txt], capsys)
    assert code == 2 and "prediction file not found" in err


@pytest.mark.parametrize("frames, what", [("20-10", "runs backwards"), ("1-3", "no annotated frame")])
def test_an_empty_or_reversed_frame_range_is_an_error(wildtrack_root, tmp_path, capsys, frames, what):
    out = tmp_path / "boxes.csv"
    code, err = _cli(["detections", "from-annotations", wildtrack_root, "--out", out, "--frames", frames], capsys)
    assert code == 2 and f"--frames '{frames}'" in err and what in err and not out.exists()


def test_a_reversed_val_frames_range_is_an_error(tmp_path, gt_txt, capsys):
    scored = tmp_path / "s.csv"
    scored.write_text("frame,x,y,score\n0,0.25,0.25,0.9\n")
    code, err = _cli(["eval", scored, "--gt", gt_txt, "--threshold-from", scored, "--val-frames", "20:10"], capsys)
    assert code == 2 and "--val-frames '20:10': the range runs backwards" in err


def test_mask_name_and_out_together_are_refused(wildtrack_root, tmp_path, capsys):
    out = tmp_path / "m.mask.json"
    code, err = _cli(["mask", wildtrack_root, "--method", "margin", "--out", out, "--name", "other"], capsys)
    assert code == 2 and "--name and --out exclude each other" in err and not out.exists()


def test_plot_curves_to_stdout_names_plot_curves(tmp_path, gt_txt, capsys):
    scored = tmp_path / "s.csv"
    scored.write_text("frame,x,y,score\n0,0.25,0.25,0.9\n")
    code, err = _cli(["eval", scored, "--gt", gt_txt, "--plot-curves", "-"], capsys)
    assert code == 2 and "--plot-curves - :" in err
    code, err = _cli(["eval", scored, "--gt", gt_txt, "--plot", "-"], capsys)
    assert code == 2 and "--plot - :" in err


# ---- numbers in messages are plain numbers ------------------------------------------------------
def test_numpy_scalars_in_any_message_print_as_plain_numbers():
    e = UsageError(f"got {np.float64(0.5)!r}, {np.int64(3)!r}, {np.float32(1.5)!r}, {np.True_!r}, "
                   f"{[np.float64(1e-5)]!r}", "f.txt", 2, hint=f"at most {np.uint16(9)!r}")
    assert str(e) == "f.txt:2: got 0.5, 3, 1.5, True, [1e-05] (at most 9)"
    assert plain_numbers("np.str_('a') np.float64(nan) np.int64(-2)") == "'a' nan -2"
    assert isinstance(e, MvbenchError)


def test_numpy_values_from_the_api_and_from_files_show_as_numbers(tmp_path, gt_txt, capsys):
    from mvbench.evaluation.scoring import evaluate

    d = pd.DataFrame({"frame": [0], "x": [0.0], "y": [0.0]})
    with pytest.raises(UsageError) as e:
        evaluate(d, d, radius=np.float64(-1))
    assert "got -1.0" in str(e.value) and "np." not in str(e.value)
    tracks = tmp_path / "t.csv"
    tracks.write_text("frame,id,x,y\n1.5,1,2,3\n")
    code, err = _cli(["eval", tracks, "--track", "--gt", tracks], capsys)
    assert code == 2 and "1.5" in err and "np." not in err


@pytest.mark.parametrize("text, expect", [
    ("4611686018427387904 1 2\n", "frame number 4611686018427387904 is too large (out of range)"),
    ("-3 1 2\n", "negative frame number -3"),
])
def test_a_whole_number_too_large_is_out_of_range_with_the_range(tmp_path, text, expect):
    p = tmp_path / "f.txt"
    p.write_text(text)
    with pytest.raises(FormatError) as e:
        read_detections(p)
    assert expect in str(e.value)
    if "out of range" in expect:
        assert "0 to 9007199254740991" in str(e.value) and "non-negative" not in str(e.value)


def test_a_too_large_track_id_is_out_of_range_with_the_range(tmp_path, capsys):
    tracks = tmp_path / "t.csv"
    tracks.write_text(f"frame,id,x,y\n1,{2 ** 64},2,3\n")       # ids are exact int64: 2^62 is a fine id
    code, err = _cli(["eval", tracks, "--track", "--gt", tracks], capsys)
    assert code == 2 and f"column id: {2 ** 64} is beyond 2^63 - 1" in err and "0 .. 2^63 - 1" in err
    assert "not a non-negative integer" not in err
