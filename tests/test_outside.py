"""annotate-outside on real data, its files, its CLI and its building blocks (mvbench.outside.annotate).

Run with ``-s`` to print the real-data figures quoted in docs/outside.md::

    python -m pytest -q -s tests/test_outside.py -k figures
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mvbench.cli import main
from mvbench.datasets import load_dataset
from mvbench.views.detections2d import detections_from_annotations, write_detections2d
from mvbench.errors import UsageError
from mvbench.outside.annotate import (REPORT_NAME, FrameResult, OutsideParams, Proposal, _project_person, annotate_frame,
                             annotate_outside, parse_frames, standing_point_fn, track)

from conftest import need_data
from test_outside_synth import make_scene


@pytest.fixture(scope="module")
def scene_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("scene")
    make_scene(root, frames=3, seed=11)
    return root


def outsider_errors(ds, frame=0, params=None, only_outside=True):
    """Errors (m) of the proposals made from the sample's outsider boxes, with their view counts."""
    d = detections_from_annotations(ds, frames=[frame], outside=True, with_source=True)
    if only_outside:
        d = d[d.source == "outside"].reset_index(drop=True)
    r = annotate_frame(ds, frame, d, params)
    truth = {o.id: o for o in ds.outside(frame)}
    errs, views = [], []
    accepted = len(r.outside) + len(r.inside)
    for q in r.outside + r.inside + [x[0] for x in r.rejected]:
        ids = [int(d.loc[k, "person"]) for k in q.detections.values() if d.loc[k, "source"] == "outside"]
        if not ids:
            continue
        pid = max(set(ids), key=ids.count)
        errs.append(float(np.linalg.norm(q.xy - truth[pid].xy)))
        views.append(len(q.views) if len(errs) <= accepted else -len(q.views))  # < 0: rejected
    return r, np.array(errs), np.array(views), len(truth)


# ---- real data -------------------------------------------------------------------------------
def test_multiviewx_plus_outsiders_are_recovered(mvx_plus):
    r, errs, views, n_true = outsider_errors(mvx_plus)
    accepted = len(r.outside)
    assert accepted >= 0.8 * n_true
    assert len(r.inside) == 0
    assert np.median(errs) < 1.0 and np.percentile(errs, 90) < 2.5
    assert np.median(errs[views > 1]) < 0.15  # several views pin people down
    assert np.median(errs[views > 0]) < 1.0


def test_multiviewx_plus_written_files_round_trip_through_the_loader(mvx_plus, tmp_path):
    root = tmp_path / "mvx"
    root.mkdir()
    for name in ("calibrations", "annotations_positions"):
        (root / name).symlink_to(mvx_plus.root / name)
    d = detections_from_annotations(mvx_plus, outside=True)
    write_detections2d(tmp_path / "d.csv", d)
    rep = main_report(root, tmp_path / "d.csv")
    ds2 = load_dataset(root)
    assert ds2.kind == "multiviewx+"
    assert len(ds2.outside(0)) == rep["frames"][0]["outside"] > 0
    res = annotate_outside(mvx_plus, d, frames=[0])[0]
    got = sorted(tuple(np.round(o.xy, 3)) for o in ds2.outside(0))
    want = sorted(tuple(np.round(q.xy, 3)) for q in res.outside)
    np.testing.assert_allclose(got, want, atol=2e-3)


def main_report(root, dets, *extra):
    main(["annotate-outside", str(root), "--detections", str(dets), *extra])
    out = Path(root) / "annotations_positions_outside"
    return json.loads((out / REPORT_NAME).read_text())


def test_wildtrack_annotated_boxes_are_all_filtered(wildtrack):
    frames = wildtrack.frames[::8]
    d = detections_from_annotations(wildtrack, frames)
    res = annotate_outside(wildtrack, d, frames=frames)
    assert sum(r.n_detections for r in res) == len(d) > 4000
    assert all(set(r.labels) == {"annotated"} for r in res)
    assert sum(len(r.outside) + len(r.inside) + len(r.rejected) for r in res) == 0


def test_wildtrack_jittered_annotated_boxes_propose_nothing(wildtrack):
    frames = wildtrack.frames[::20]
    d = detections_from_annotations(wildtrack, frames, jitter=3, miss=0.1, seed=2)
    res = annotate_outside(wildtrack, d, frames=frames)
    assert sum(len(r.outside) + len(r.inside) for r in res) == 0


def test_dropped_annotation_box_is_reported_as_missing(mvx_plus):
    """Remove one annotated box: the detection of that person in that view is a missing box."""
    from mvbench.datasets.annotations import FrameAnnotations
    a = mvx_plus.annotations(0)
    d = detections_from_annotations(mvx_plus, frames=[0], with_source=True)
    w, h = mvx_plus.cameras[0].image_size
    b = a.boxes
    ok = (~np.isnan(b[:, :, 0])) & (b[:, :, 1] > 5) & (b[:, :, 3] < h - 5) & (b[:, :, 0] > 5) & (b[:, :, 2] < w - 5)
    i, v = np.argwhere(ok)[0]
    boxes = a.boxes.copy()
    boxes[i, v] = np.nan
    fake = load_dataset(mvx_plus.root)
    fake._ann[0] = FrameAnnotations(a.ids, a.pids, boxes)
    r = annotate_frame(fake, 0, d[d.frame == 0])
    assert [(m["person"], m["view"]) for m in r.missing_boxes] == [(int(a.ids[i]), int(v))]
    assert not r.outside and not r.inside


@pytest.mark.parametrize("body_radius", [0.0, 0.15])
def test_figures_multiviewx_plus(mvx_plus, body_radius, capsys):
    """Prints the real-data figures of docs/outside.md."""
    r, errs, views, n_true = outsider_errors(mvx_plus, params=OutsideParams(body_radius=body_radius))
    acc = errs[views > 0]
    with capsys.disabled():
        print(f"\nMultiviewX+ sample frame 0, body_radius {body_radius}: {n_true} outsiders, {len(r.outside)} "
              f"proposed, {len(r.rejected)} rejected; accepted: median {np.median(acc):.3f} m, p90 "
              f"{np.percentile(acc, 90):.3f} m; all {len(errs)} incl. rejected: median {np.median(errs):.3f} m, p90 "
              f"{np.percentile(errs, 90):.3f} m; seen in 2+ views ({(views > 1).sum()}): median "
              f"{np.median(errs[views > 1]):.3f} m; single view: median {np.median(errs[np.abs(views) == 1]):.3f} m")
    assert len(errs) >= n_true - 3


# ---- files, refusal, determinism -------------------------------------------------------------
def test_rerun_is_byte_identical_and_refuses_without_force(scene_root, tmp_path):
    pytest.importorskip("cv2")  # the images extra (the minimum-versions CI job has none)
    pytest.importorskip("matplotlib")  # the images extra (the minimum-versions CI job has none)
    ds = load_dataset(scene_root)
    det = tmp_path / "d.csv"
    write_detections2d(det, detections_from_annotations(ds, outside=True, jitter=1, miss=0.1, false=0.05, seed=2))
    out, rev = tmp_path / "out", tmp_path / "rev"
    args = ["annotate-outside", str(scene_root), "--detections", str(det), "--out", str(out), "--review", str(rev),
            "--frames", "1", "--track"]
    main(args)
    files = sorted(p for p in list(out.iterdir()) + list(rev.iterdir()))
    assert [p.name for p in files] == ["00001_outside.json", REPORT_NAME, "00001.png"]
    first = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in files}
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2
    assert {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in files} == first
    main(args + ["--force"])
    assert {p: p.read_bytes() for p in files} == {p: v[0] for p, v in first.items()}


def test_refusal_happens_before_anything_is_written(scene_root, tmp_path):
    ds = load_dataset(scene_root)
    det = tmp_path / "d.csv"
    write_detections2d(det, detections_from_annotations(ds, outside=True))
    out = tmp_path / "out"
    out.mkdir()
    (out / "00001_outside.json").write_text("mine")
    with pytest.raises(SystemExit):
        main(["annotate-outside", str(scene_root), "--detections", str(det), "--out", str(out)])
    assert sorted(p.name for p in out.iterdir()) == ["00001_outside.json"]
    assert (out / "00001_outside.json").read_text() == "mine"


def test_output_follows_the_multiviewx_plus_schema(scene_root, tmp_path):
    ds = load_dataset(scene_root)
    det = tmp_path / "d.csv"
    write_detections2d(det, detections_from_annotations(ds, frames=[0], outside=True))
    main(["annotate-outside", str(scene_root), "--detections", str(det), "--out", str(tmp_path / "o")])
    data = json.loads((tmp_path / "o" / "00000_outside.json").read_text())
    assert [c["cam_id"] for c in data] == list(range(1, ds.n_views + 1))
    o = next(o for c in data for o in c["outsiders"])
    assert {"outside_id", "2d", "3d", "xmin", "ymin", "xmax", "ymax", "standing_point_2d", "standing_point_world"} <= set(o)
    cam = ds.cameras[next(c["cam_id"] for c in data if o in c["outsiders"]) - 1]
    np.testing.assert_allclose(cam.project(np.array([o["3d"]]))[0], o["2d"], atol=0.01)
    # the same person carries the same world point in every camera
    by_person = {}
    for c in data:
        for x in c["outsiders"]:
            by_person.setdefault(x["mvbench"]["person"], set()).add(tuple(x["3d"]))
    assert all(len(s) == 1 for s in by_person.values())


def test_cli_errors_are_one_line(scene_root, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["annotate-outside", str(scene_root), "--detections", str(tmp_path / "nope.csv"), "--out", str(tmp_path)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "nope.csv" in err and len(err.strip().splitlines()) == 1


# ---- building blocks -------------------------------------------------------------------------
def test_projected_person_is_the_foot_and_crown_for_a_segment(mvx_plus):
    cam = mvx_plus.cameras[2]
    xy = np.array([[10.0, 5.0], [3.0, 12.0]])
    bottom, top = _project_person(cam, xy, np.array([1.8, 1.6]), radius=0.0, box=False)
    np.testing.assert_allclose(bottom, cam.project(np.column_stack([xy, np.zeros(2)])))
    crown = cam.project(np.column_stack([xy, [1.8, 1.6]]))
    np.testing.assert_allclose(top[:, 1], crown[:, 1])


def test_single_box_is_cast_back_to_its_ground_point(mvx_plus):
    """A box drawn from a known ground point and height comes back to that point."""
    import pandas as pd
    o = mvx_plus.outside(0)[0]
    v = next(k for k, b in enumerate(o.boxes) if b is not None)
    cam, xy = mvx_plus.cameras[v], (o.xy + [0.3, -0.2])[None]
    bottom, top = _project_person(cam, xy, [1.75], 0.0)
    box = [bottom[0, 0] - 15, top[0, 1], bottom[0, 0] + 15, bottom[0, 1]]
    d = pd.DataFrame([[0, v, *box, 1.0]], columns=["frame", "view", "xmin", "ymin", "xmax", "ymax", "score"])
    r = annotate_frame(mvx_plus, 0, d, OutsideParams(min_confidence=0))
    (q,) = r.outside
    assert np.linalg.norm(q.xy - xy[0]) < 0.01 and abs(q.height - 1.75) < 0.01


def test_tracking_links_nearby_people():
    def frame(f, pts):
        return FrameResult(f, 0, np.zeros(0, str), [Proposal(np.array(p, float), 1.7, {}, {}, {}) for p in pts])
    res = [frame(0, [(0, 0), (10, 0)]), frame(5, [(10.3, 0.1), (0.2, 0.0), (30, 30)]), frame(10, [(0.5, 0.2)])]
    track(res, gate=1.0)
    ids = [[q.track for q in r.outside] for r in res]
    assert ids[1][1] == ids[0][0] and ids[1][0] == ids[0][1] and ids[1][2] not in ids[0]
    assert ids[2][0] == ids[0][0]


def test_parse_frames():
    assert parse_frames("0,5,10-20", [0, 5, 10, 15, 20, 25]) == [0, 5, 10, 15, 20]
    assert parse_frames(None, [0]) is None
    with pytest.raises(UsageError):
        parse_frames("7", [0, 5])
    with pytest.raises(UsageError):
        parse_frames("a-b", [0, 5])


def test_standing_point_model_errors(tmp_path):
    with pytest.raises(UsageError):
        standing_point_fn("model:" + str(tmp_path / "missing.pt"))
    with pytest.raises(UsageError):
        standing_point_fn("head")


def test_standing_point_model_from_a_saved_regressor(mvx_plus, tmp_path):
    torch = pytest.importorskip("torch")
    standing = pytest.importorskip("mvbench.views.standing")
    reg = standing.StandingRegressor(mvx_plus.n_views, hidden=8)
    torch.save({"standing": reg.state()}, tmp_path / "model.pt")
    fn = standing_point_fn(f"model:{tmp_path / 'model.pt'}")
    d = detections_from_annotations(mvx_plus, frames=[0], outside=True)
    sp = fn(mvx_plus, 0, d)
    want = reg.predict(d[["xmin", "ymin", "xmax", "ymax"]].to_numpy(), d["view"].to_numpy(), mvx_plus.cameras)
    np.testing.assert_allclose(sp, want)
    r = annotate_frame(mvx_plus, 0, d, standing=fn)  # runs end to end with a point model
    assert r.n_detections == len(d)


def test_smoothing_reduces_frame_to_frame_noise():
    from mvbench.outside.annotate import smooth_tracks
    rng = np.random.default_rng(0)
    truth = np.array([[1.0 + 0.3 * t, 2.0 - 0.1 * t] for t in range(12)])
    noisy = truth + rng.normal(0, 0.3, truth.shape)
    res = [FrameResult(5 * t, 0, np.zeros(0, str), [Proposal(noisy[t].copy(), 1.7, {}, {}, {}, track=0)])
           for t in range(12)]
    smooth_tracks(res, window=2)
    got = np.array([r.outside[0].xy for r in res])
    raw = np.array([r.outside[0].raw_xy for r in res])
    np.testing.assert_allclose(raw, noisy)
    assert np.sqrt(np.mean((got - truth) ** 2)) < 0.7 * np.sqrt(np.mean((noisy - truth) ** 2))


def test_wildtrack_result_loads_as_wildtrack_plus(wildtrack, tmp_path):
    root = tmp_path / "wt"
    root.mkdir()
    for name in ("calibrations", "annotations_positions"):
        (root / name).symlink_to(wildtrack.root / name)
    det = tmp_path / "d.csv"
    write_detections2d(det, detections_from_annotations(wildtrack, frames=[0, 5]))
    rep = main_report(root, det)
    assert rep["totals"]["outside"] == 0
    out = root / "annotations_positions_outside"
    # Wildtrack+ files are <frame>_all.json (cm), the name MvCHM's Wildtrack loader opens
    assert sorted(p.name for p in out.glob("*.json")) == ["00000000_all.json", "00000005_all.json", REPORT_NAME]
    ds = load_dataset(root)
    assert ds.kind == "wildtrack+" and ds.outside(0) == [] and ds.outside(5) == []
    # only frames 0 and 5 are annotated "+": the others have no file, which is not "nobody outside"
    assert ds.outside_frames == [0, 5] and ds.outside(10) is None
    from test_outside_mvchm import mvchm_read_outside
    read = mvchm_read_outside(root)  # MvCHM's Wildtrack loader, restated: finds both files, nobody in them
    assert read["00000000"] == [] and read["00000005"] == [] and read["00000010"] is None
