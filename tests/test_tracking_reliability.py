"""Tracking never gives a silent wrong number: each class of bad input ends in the right result or
a one-line MvbenchError (exit status 2 from the CLI), and nothing on disk is lost.

Classes: frames and ids beyond float64's exact integers (every track format); track files that
detection eval's checks would refuse (wrong unit, swapped axes, EarlyBird cells holding metres,
frames as split indices) and an empty GT file; the identity assignment's memory with many ids;
the tracker's numeric options; and fuzzed track files (bytes and fields)."""
from __future__ import annotations

import json
import tracemalloc
from decimal import Decimal

import numpy as np
import pandas as pd
import pytest

from clirun import run
from fuzzing import assert_same_or_refused, field_mutants, mutants
from mvbench.errors import MvbenchError
from mvbench.grid import WILDTRACK_GRID
from mvbench.tracking.files import read_tracks, write_tracks
from mvbench.tracking.metrics import track_metrics
from test_tracking_metrics import oracle_motmetrics

BIG = 2 ** 53                                    # float64 holds every integer below this, not above
TRACK_FORMATS = ("csv", "json", "earlybird", "tracktacular")
MVDET_TRACKS = "leaderboard/predictions/mvdet-demo-wildtrack.tracks.csv"


def _one_line_error(capsys, argv) -> str:
    """stderr of ``mvbench ARGV``, asserted to exit with 2 and one line, no traceback."""
    code = run(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.startswith("mvbench: error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# ---------------------------------------------------------------------------------------------
# frames and ids are exact int64 in every track format
# ---------------------------------------------------------------------------------------------
def _switch_scene(id_base: int, frame_base: int = 0):
    """One GT id over six frames; the prediction follows it as id A for five frames, then as id
    A + 1: one identity switch (MOTA = IDF1 = 83.3). With A >= 2^53, A and A + 1 are one float."""
    frames = frame_base + np.arange(6) * 5
    gt = pd.DataFrame({"frame": frames, "id": 3, "x": 1.0, "y": 2.0})
    pred = pd.DataFrame({"frame": frames, "id": [id_base] * 5 + [id_base + 1], "x": 1.2, "y": 2.0})
    return gt, pred


@pytest.mark.parametrize("fmt", TRACK_FORMATS)
@pytest.mark.parametrize("id_base, frame_base", [(BIG, 0), (2 ** 63 - 2, 0), (7, BIG + 1), (2 ** 62, 2 ** 63 - 26)])
def test_frames_and_ids_beyond_2_53_are_read_exactly(tmp_path, fmt, id_base, frame_base):
    gt, pred = _switch_scene(id_base, frame_base)
    path = tmp_path / f"p.{fmt}"
    write_tracks(pred, path, fmt, grid=WILDTRACK_GRID)
    got = read_tracks(path, fmt, grid=WILDTRACK_GRID)
    assert got["id"].tolist() == pred["id"].tolist() and got["frame"].tolist() == pred["frame"].tolist()
    assert got["id"].dtype == np.int64 and got["frame"].dtype == np.int64
    small = got.assign(id=np.unique(got["id"], return_inverse=True)[1], frame=got["frame"] - frame_base)
    m = track_metrics(gt, got)                   # py-motmetrics itself goes through floats: it gets
    want = oracle_motmetrics(gt.assign(frame=gt["frame"] - frame_base), small, 1.0)   # small numbers, same order
    assert m["IDSW"] == want["IDSW"] == 1
    assert m["MOTA"] == pytest.approx(want["MOTA"]) and m["MOTA"] == pytest.approx(250 / 3)
    assert m["IDF1"] == pytest.approx(want["IDF1"]) and m["IDF1"] == pytest.approx(250 / 3)


@pytest.mark.parametrize("fmt", ("csv", "earlybird"))
def test_a_repeated_large_id_is_named_exactly(tmp_path, fmt):
    ids = [BIG + 1, BIG, BIG + 1]                # two distinct ids; BIG + 1 twice in frame 0
    t = pd.DataFrame({"frame": [0, 0, 0], "id": ids, "x": [1.0, 2.0, 3.0], "y": [1.0, 1.0, 1.0]})
    path = tmp_path / f"dup.{fmt}"
    body = "".join(f"0,{i},{x},1\n" for i, x in zip(ids, t["x"])) if fmt == "csv" else \
        "".join(f"0.000000,{i}.000000,-1,-1,-1,-1,1,{x * 40},400,-1\n" for i, x in zip(ids, t["x"]))
    path.write_text(("frame,id,x,y\n" if fmt == "csv" else "") + body)
    with pytest.raises(MvbenchError, match=f"id {BIG + 1} appears twice in frame 0"):
        read_tracks(path, fmt, grid=WILDTRACK_GRID)


@pytest.mark.parametrize("text, what", [
    ("frame,id,x,y\n0,9223372036854775808,1,1\n", "beyond 2\\^63 - 1"),
    ("frame,id,x,y\n0,1e19,1,1\n", "beyond 2\\^63 - 1"),
    ("frame,id,x,y\n18446744073709551616,1,1,1\n", "beyond 2\\^63 - 1"),
    ("frame,id,x,y\n0,9007199254740993.5,1,1\n", "not a non-negative integer"),
    ('{"mvbench_tracks": 1, "tracks": [{"frame": 0, "id": 9223372036854775808, "x": 1, "y": 1}]}',
     "beyond 2\\^63 - 1"),
    ('{"mvbench_tracks": 1, "tracks": [{"frame": 9.3e18, "id": 1, "x": 1, "y": 1}]}', "beyond 2\\^63 - 1"),
    ('{"mvbench_tracks": 1, "tracks": [{"frame": 0, "id": 1, "x": 1' + "0" * 400 + ', "y": 1}]}',
     "too large for a float"),
    ("0.000000,1e19,-1,-1,-1,-1,1,0,0,-1\n", "beyond 2\\^63 - 1"),
])
def test_frames_and_ids_out_of_range_are_refused_on_one_line(tmp_path, text, what):
    path = tmp_path / ("t.json" if text.startswith("{") else "t.txt")
    path.write_text(text)
    with pytest.raises(MvbenchError, match=what) as e:
        read_tracks(path, grid=WILDTRACK_GRID)
    assert "\n" not in str(e.value) and str(path) in str(e.value)


def test_float_ids_from_2_53_on_are_refused_not_rounded():
    t = pd.DataFrame({"frame": [0], "id": [float(BIG)], "x": [0.0], "y": [0.0]})
    with pytest.raises(MvbenchError, match="2\\^53 or more"):
        track_metrics(t, t)


# ---------------------------------------------------------------------------------------------
# eval --track: the detection checks, the frames, the GT file
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def mvdet_tracks():
    from pathlib import Path
    return read_tracks(Path(__file__).resolve().parents[1] / MVDET_TRACKS)


def _misread(t: pd.DataFrame, how: str, tmp_path):
    """A track file with one of the mistakes the checks catch, and the format to read it as."""
    path = tmp_path / f"{how}.txt"
    if how == "cm":
        write_tracks(t.assign(x=t["x"] * 100, y=t["y"] * 100), path.with_suffix(".csv"))
        return path.with_suffix(".csv"), "csv"
    if how == "swapped":
        write_tracks(t.assign(x=t["y"], y=t["x"]), path.with_suffix(".csv"))
        return path.with_suffix(".csv"), "csv"
    if how == "earlybird-metres":            # metres written where EarlyBird's cells belong
        path.write_text("".join(f"{f}.000000,{i}.000000,-1.000000,-1.000000,-1.000000,-1.000000,1.000000,"
                                f"{x:f},{y:f},-1.000000\n" for f, i, x, y in
                                zip(t["frame"], t["id"], t["x"], t["y"])))
        return path, "earlybird"
    frames = np.unique(t["frame"])                # "split-index": frames 0..39 for 1800..1995
    write_tracks(t.assign(frame=np.searchsorted(frames, t["frame"])), path.with_suffix(".csv"))
    return path.with_suffix(".csv"), "csv"


@pytest.mark.parametrize("how, words, escape", [
    ("cm", "lie outside the wildtrack area", "--no-check"),
    ("swapped", "read with --axes yx", "--no-check"),
    ("earlybird-metres", "that looks like the wrong unit", "--no-check"),
    ("split-index", "they look like 0-based indices into the split", "--allow-extra-frames"),
])
def test_misread_track_files_are_one_line_errors_as_in_detection_eval(capsys, tmp_path, wildtrack_root,
                                                                      mvdet_tracks, how, words, escape):
    path, fmt = _misread(mvdet_tracks, how, tmp_path)
    argv = ["eval", path, "--format", fmt, "--track", "--root", wildtrack_root, "--bootstrap", "0"]
    out = tmp_path / "scored.json"
    assert words in _one_line_error(capsys, argv + ["--json", out])
    assert not out.exists()                        # nothing written on the error
    assert run(argv + [escape, "--json", out]) == 0    # scored as read on request: the silent number it was
    m = json.loads(out.read_text())["methods"][0]["metrics"]
    assert m["MOTA"] < 10


def test_a_misread_gt_track_file_is_a_one_line_error(capsys, tmp_path, wildtrack_root, mvdet_tracks):
    gt, _ = _misread(mvdet_tracks, "cm", tmp_path)
    pred = tmp_path / "p.csv"
    write_tracks(mvdet_tracks, pred)
    line = _one_line_error(capsys, ["eval", pred, "--track", "--gt", gt, "--root", wildtrack_root, "--bootstrap", "0"])
    assert "GT rows" in line and "--unit cm" in line


def test_a_well_read_track_file_scores_as_before(tmp_path, wildtrack_root):
    from pathlib import Path
    from mvbench.tracking.eval_files import evaluate_tracks

    rep = evaluate_tracks([Path(__file__).resolve().parents[1] / MVDET_TRACKS], root=wildtrack_root, bootstrap=0)
    m = rep.methods[0].metrics
    assert (round(m["MOTA"], 1), round(m["IDF1"], 1), round(m["HOTA"], 1)) == (88.9, 91.7, 77.9)
    assert rep.warnings == []


@pytest.mark.parametrize("fmt, text", [("csv", "frame,id,x,y\n"), ("csv", "frame,id,x,y,score\n\n"),
                                       ("json", '{"mvbench_tracks": 1, "tracks": []}')])
def test_an_empty_gt_track_file_is_a_one_line_error(capsys, tmp_path, fmt, text):
    gt = tmp_path / f"gt.{fmt}"
    gt.write_text(text)
    pred = tmp_path / "p.csv"
    write_tracks(pd.DataFrame({"frame": [0], "id": [1], "x": [0.0], "y": [0.0]}), pred)
    assert "GT track file has no rows" in _one_line_error(capsys, ["eval", pred, "--track", "--gt", gt])
    from mvbench.tracking.eval_files import evaluate_tracks
    with pytest.raises(MvbenchError, match="GT track file has no rows"):
        evaluate_tracks([str(pred)], gt=str(gt), bootstrap=0)


# ---------------------------------------------------------------------------------------------
# the identity assignment: per connected component, exact, memory of the largest component
# ---------------------------------------------------------------------------------------------
def _many_ids(n: int, per_frame: int, seed: int, spacing: float):
    """``n`` one-row GT tracks, ``per_frame`` per frame ``spacing`` m apart, and one-row
    predictions near them (some missed, some doubled: components of several ids)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    gt = pd.DataFrame({"frame": k // per_frame, "id": k, "x": (k % per_frame) * spacing, "y": np.zeros(n)})
    keep = rng.random(n) > 0.1
    p = gt[keep].assign(x=lambda d: d["x"] + rng.normal(0, 0.4, len(d)))
    extra = gt.sample(n // 5, random_state=seed).assign(x=lambda d: d["x"] + 0.5)
    pred = pd.concat([p, extra], ignore_index=True)
    pred["id"] = 10 * n + rng.permutation(len(pred)) // 2      # ids shared by two rows: chains
    return gt, pred.drop_duplicates(["frame", "id"])


@pytest.mark.parametrize("seed, spacing", [(0, 1.2), (1, 0.8), (2, 3.0)])
def test_identity_of_many_ids_equals_motmetrics(seed, spacing):
    gt, pred = _many_ids(600, 12, seed, spacing)
    m, want = track_metrics(gt, pred), oracle_motmetrics(gt, pred, 1.0)
    for k in ("IDF1", "IDP", "IDR", "MOTA"):
        assert m[k] == pytest.approx(want[k], abs=1e-9), k


def test_identity_memory_follows_the_largest_component_not_ids_squared():
    """5 000 one-row GT tracks, each matched by its own one-row prediction: a dense ids x ids
    matrix would take 200 MB (twice, with the solver's copy); the components take a few MB."""
    n = 5000
    k = np.arange(n)
    gt = pd.DataFrame({"frame": k // 20, "id": k, "x": (k % 20) * 3.0, "y": np.zeros(n)})
    pred = gt.assign(id=k + n, x=gt["x"] + 0.1)
    track_metrics(gt.iloc[:40], pred.iloc[:40])               # imports outside the measurement
    tracemalloc.start()
    m = track_metrics(gt, pred)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert m["IDF1"] == 100.0 and m["MOTA"] == 100.0
    assert peak < 50 * 2 ** 20, f"peak {peak / 2 ** 20:.0f} MB"


# ---------------------------------------------------------------------------------------------
# mvbench track: numeric options
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("option", [["--fps", "1e-300"], ["--fps", "0"], ["--fps", "-10"], ["--fps", "inf"],
                                    ["--fps", "nan"], ["--fps", "1e6"], ["--score-threshold", "nan"],
                                    ["--score-threshold", "inf"], ["--score-threshold", "-inf"]])
def test_track_refuses_non_finite_or_absurd_numbers_and_keeps_the_output(capsys, tmp_path, predictions_root, option):
    out = tmp_path / "tracks.csv"
    out.write_text("keep me")
    det = predictions_root / "mvdet_wildtrack" / "test-demo.txt"
    line = _one_line_error(capsys, ["track", det, "--dataset", "wildtrack", "--out", out, "--force", *option])
    assert option[0].lstrip("-").replace("-", "_") in line
    assert out.read_text() == "keep me"


# ---------------------------------------------------------------------------------------------
# fuzzed track files: read exactly as an independent reading, or refused on one line
# ---------------------------------------------------------------------------------------------
def _exact_int(tok) -> int | None:
    d = Decimal(tok.strip()) if isinstance(tok, str) else Decimal(tok)
    return int(d) if d.is_finite() and d == d.to_integral_value() and 0 <= d < 2 ** 63 else None


def _reference_text(blob: bytes, cols: tuple, frame_col: int, id_col: int, header: bool):
    """Frames, ids, x, y (as written: metres or cells) of a comma-separated track text, read
    with Decimal and float only; None where a row is not plain numbers."""
    try:
        lines = [ln for ln in blob.decode("utf-8").split("\n") if ln.strip()]
    except UnicodeDecodeError:
        return None
    if header:
        if not lines or [c.strip().lower() for c in lines[0].split(",")] != list(cols):
            return None
        lines = lines[1:]
    rows = []
    try:
        for ln in lines:
            toks = [t.strip() for t in ln.split(",")]
            if len(toks) != len(cols):
                return None
            f, i = _exact_int(toks[frame_col]), _exact_int(toks[id_col])
            x, y = float(toks[cols.index("x")]), float(toks[cols.index("y")])
            if f is None or i is None or not np.isfinite([x, y]).all():
                return None
            rows.append((f, i, x, y))
    except (ArithmeticError, ValueError):
        return None
    rows.sort(key=lambda r: (r[0], r[1]))
    return rows


def _reference_json(blob: bytes):
    try:
        doc = json.loads(blob.decode("utf-8"), parse_float=Decimal)
        rows = [(_exact_int(r["frame"]), _exact_int(r["id"]), float(r["x"]), float(r["y"])) for r in doc["tracks"]]
    except (ValueError, ArithmeticError, KeyError, TypeError, RecursionError):
        return None
    if any(f is None or i is None for f, i, _, _ in rows):
        return None
    return sorted(rows, key=lambda r: (r[0], r[1]))


_MOT_COLS = ("frame", "id", "a", "b", "c", "d", "score", "x", "y", "e")


def _same(cells: bool):
    def same(got, want) -> bool:
        xy = got[["x", "y"]].to_numpy()
        if cells:
            xy = WILDTRACK_GRID.xy_to_cell(xy, rounding=False)
        w = np.array([r[2:] for r in want], np.float64).reshape(-1, 2)
        return (got["frame"].tolist() == [r[0] for r in want] and got["id"].tolist() == [r[1] for r in want]
                and np.allclose(xy, w, rtol=1e-12, atol=1e-9))
    return same


@pytest.fixture(scope="module")
def track_samples(tmp_path_factory, mvdet_tracks):
    """The first 40 rows of MVDet's Wildtrack tracks in each format, ids raised past 2^53."""
    t = mvdet_tracks.iloc[:40].assign(id=lambda d: d["id"] + BIG, score=0.5)
    d = tmp_path_factory.mktemp("tracks")
    out = {}
    for fmt in ("csv", "json", "earlybird"):
        write_tracks(t, d / f"t.{fmt}", fmt, grid=WILDTRACK_GRID)
        out[fmt] = (d / f"t.{fmt}").read_bytes()
    return out


_REFERENCES = {
    "csv": (lambda b: _reference_text(b, ("frame", "id", "x", "y", "score"), 0, 1, True), _same(False)),
    "json": (_reference_json, _same(False)),
    "earlybird": (lambda b: _reference_text(b, _MOT_COLS, 0, 1, False), _same(True)),
}


@pytest.mark.parametrize("fmt", ["csv", "json", "earlybird"])
@pytest.mark.parametrize("seed", [0, 1])
def test_fuzzed_track_files_are_read_exactly_or_refused_on_one_line(tmp_path, track_samples, fmt, seed):
    def read(path):
        return read_tracks(path, fmt, grid=WILDTRACK_GRID)
    reference, same = _REFERENCES[fmt]
    data = track_samples[fmt]
    path = tmp_path / f"m.{fmt}"
    n = 150
    refused_bytes = assert_same_or_refused(read, reference, same, path, mutants(data, seed, n))
    refused_fields = assert_same_or_refused(read, reference, same, path,
                                            field_mutants(data, seed, n, b"," if fmt != "json" else b", "))
    assert 0 < refused_bytes < n and 0 < refused_fields < n
