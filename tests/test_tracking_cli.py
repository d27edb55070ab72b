"""`mvbench track`: detections in, tracks out; errors are one line and exit status 2."""
from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from mvbench.tracking.files import read_tracks
from mvbench.tracking.run import track_file


def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mvbench", "track", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


def test_track_command_writes_csv_tracks_of_real_detections(tmp_path, predictions_root):
    out = tmp_path / "tracks.csv"
    r = _run(predictions_root / "mvdet_wildtrack" / "test-demo.txt", "--dataset", "wildtrack", "--out", out)
    assert r.returncode == 0, r.stderr
    t = read_tracks(out)
    assert len(t) > 900 and 30 < t["id"].nunique() < 80 and set(t["frame"]) <= set(range(1800, 2000, 5))
    assert out.read_text().startswith("frame,id,x,y\n")


def test_track_command_refuses_to_overwrite(tmp_path, predictions_root):
    out = tmp_path / "tracks.csv"
    out.write_text("keep me")
    r = _run(predictions_root / "mvdet_wildtrack" / "test-demo.txt", "--dataset", "wildtrack", "--out", out)
    assert r.returncode == 2 and "already exists" in r.stderr and "Traceback" not in r.stderr
    assert out.read_text() == "keep me"


def test_track_command_needs_a_frame_rate(tmp_path):
    det = tmp_path / "d.csv"
    pd.DataFrame({"frame": [0, 1], "x": [0.0, 0.1], "y": [0.0, 0.0]}).to_csv(det, index=False)
    r = _run(det, "--out", tmp_path / "t.csv")
    assert r.returncode == 2 and "frame rate" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_api_writes_the_same_file_as_the_command(tmp_path, predictions_root):
    src = predictions_root / "mvdet_wildtrack" / "test-demo.txt"
    _run(src, "--dataset", "wildtrack", "--out", tmp_path / "cli.csv")
    s = track_file(src, tmp_path / "api.csv", dataset="wildtrack")
    assert (tmp_path / "cli.csv").read_bytes() == (tmp_path / "api.csv").read_bytes()
    assert s["settings"]["fps"] == 10 and s["tracks"] == read_tracks(tmp_path / "api.csv")["id"].nunique()


def test_earlybird_output_round_trips(tmp_path, predictions_root):
    src = predictions_root / "mvdet_wildtrack" / "test-demo.txt"
    track_file(src, tmp_path / "t.csv", dataset="wildtrack")
    track_file(src, tmp_path / "mota_pred.txt", dataset="wildtrack", out_format="earlybird")
    from mvbench.grid import WILDTRACK_GRID
    a = read_tracks(tmp_path / "t.csv")
    b = read_tracks(tmp_path / "mota_pred.txt", grid=WILDTRACK_GRID)
    assert (a[["frame", "id"]].to_numpy() == b[["frame", "id"]].to_numpy()).all()
    assert abs(a["x"].to_numpy() - b["x"].to_numpy()).max() < 1e-6


def test_bad_out_format_is_an_error(tmp_path):
    from mvbench.errors import UsageError
    with pytest.raises(UsageError, match="track format"):
        track_file(tmp_path / "d.csv", tmp_path / "t.csv", dataset="wildtrack", out_format="xml")


def test_evaluate_tracks_on_the_test_split(tmp_path, predictions_root, data_root):
    from mvbench.tracking.eval_files import evaluate_tracks
    out = tmp_path / "t.csv"
    track_file(predictions_root / "mvdet_wildtrack" / "test-demo.txt", out, dataset="wildtrack")
    r = evaluate_tracks([str(out)], root=str(data_root / "wildtrack"), bootstrap=0)
    [m] = r.methods
    assert r.settings["radius"] == 1.0 and len(r.frames) == 40 and r.gt_changes == []
    assert m.outside_rows == 0 and m.n_frames == 40
    assert 80 < m.metrics["MOTA"] < 95 and 85 < m.metrics["IDF1"] < 95


def test_evaluate_tracks_splits_gt_jumps_on_all_frames(tmp_path, wildtrack, data_root):
    """Strict mode splits the GT ids at impossible jumps (9 on all frames), so the GT as a track
    file (which keeps the reused ids) is no longer perfect; motmetrics mode keeps the GT as is."""
    from mvbench.tracking.eval_files import evaluate_tracks
    from mvbench.tracking.files import write_tracks
    out = tmp_path / "gt.csv"
    write_tracks(wildtrack.ground_truth("all"), out)
    root = str(data_root / "wildtrack")
    split = evaluate_tracks([str(out)], root=root, split="all", bootstrap=0)
    kept = evaluate_tracks([str(out)], root=root, split="all", bootstrap=0, compat="motmetrics")
    assert kept.methods[0].metrics["IDF1"] == 100 and len(split.gt_changes) == 9
    assert split.methods[0].metrics["IDSW"] == 0 and split.methods[0].metrics["IDF1"] < 100


def test_evaluate_tracks_compat_reads_their_files_in_file_order(tmp_path, wildtrack):
    from mvbench.grid import WILDTRACK_GRID
    from mvbench.tracking.compat import mot_bev_compat
    from mvbench.tracking.eval_files import evaluate_tracks
    from mvbench.tracking.files import write_tracks
    gt = wildtrack.ground_truth("test")
    write_tracks(gt, tmp_path / "mota_gt.txt", "earlybird", grid=WILDTRACK_GRID)
    pred = gt.assign(x=gt["x"] + 0.3).sample(frac=1, random_state=0)
    (tmp_path / "mota_pred.txt").write_text("".join(
        f"{f:f},{i:f},-1,-1,-1,-1,1,{(x + 3) / 0.025:f},{(y + 9) / 0.025:f},-1\n"
        for f, i, x, y in zip(pred["frame"], pred["id"], pred["x"], pred["y"])))
    r = evaluate_tracks([str(tmp_path / "mota_pred.txt")], dataset="wildtrack", gt=str(tmp_path / "mota_gt.txt"),
                        compat="motmetrics")
    direct = mot_bev_compat(read_tracks(tmp_path / "mota_gt.txt", grid=WILDTRACK_GRID, keep_order=True),
                            read_tracks(tmp_path / "mota_pred.txt", grid=WILDTRACK_GRID, keep_order=True),
                            WILDTRACK_GRID)
    summary = r.methods[0].compat_summary
    assert summary == direct and abs(summary["motp"] - 0.3) < 1e-6


def test_grid_cell_detections_need_a_dataset(tmp_path, predictions_root):
    from mvbench.errors import UsageError
    with pytest.raises(UsageError, match="grid cells"):
        track_file(predictions_root / "mvdet_wildtrack" / "test-demo.txt", tmp_path / "t.csv", fps=10)


def test_evaluate_tracks_compat_on_a_tracktacular_file_gives_overall(tmp_path, wildtrack):
    from mvbench.tracking.eval_files import evaluate_tracks
    gt = wildtrack.ground_truth("test")
    text = "".join(f"{s},{f},{i},-1,-1,-1,-1,1,{(x + 3) / 0.025:f},{(y + 9) / 0.025:f},-1\n"
                   for s in (0, 1) for f, i, x, y in zip(gt["frame"], gt["id"], gt["x"], gt["y"]))
    (tmp_path / "gt.txt").write_text(text)
    (tmp_path / "pred.txt").write_text(text)
    r = evaluate_tracks([str(tmp_path / "pred.txt")], dataset="wildtrack", gt=str(tmp_path / "gt.txt"),
                        compat="motmetrics")
    [m] = r.methods
    assert set(m.sequences) == {0, 1} and m.compat_summary["mota"] == 1.0
    assert m.compat_summary["num_unique_objects"] == 2 * gt["id"].nunique()


def test_a_gt_file_with_dataset_and_split_scores_the_split(tmp_path, wildtrack):
    """--gt FILE --dataset NAME --split test: the split's frames of the real dataset (no folder
    needed), in both modes; the prediction's other frames are not scored."""
    from mvbench.tracking.eval_files import evaluate_tracks
    from mvbench.tracking.files import write_tracks
    gt = tmp_path / "gt.csv"
    write_tracks(wildtrack.ground_truth("all"), gt)
    test = evaluate_tracks([str(gt)], dataset="wildtrack", gt=str(gt), split="test", bootstrap=0,
                           allow_extra_frames=True)
    every = evaluate_tracks([str(gt)], dataset="wildtrack", gt=str(gt), bootstrap=0)
    assert test.methods[0].n_frames == 40 and every.methods[0].n_frames == len(wildtrack.split("all"))
    mot = evaluate_tracks([str(gt)], dataset="wildtrack", gt=str(gt), split="test", compat="motmetrics")
    assert mot.methods[0].metrics["MOTA"] == 100
