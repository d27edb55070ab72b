"""Cardboard geometry: boxes + standing points -> world point clouds (mvbench.baseline.cardboard)."""
from __future__ import annotations

import numpy as np
import pytest

from mvbench.baseline.cardboard import build_cardboards, parse_height
from mvbench.errors import UsageError
from mvbench.geometry import Camera
from mvbench.grid import GroundGrid

GRID = GroundGrid((-20.0, -5.0), 0.1, (400, 400))


def look_at(centre, target, f=1100.0, roll_deg=0.0) -> Camera:
    """A 1920x1080 pinhole camera at ``centre`` looking at ``target`` (metres)."""
    C = np.asarray(centre, float)
    fwd = np.asarray(target, float) - C
    fwd /= np.linalg.norm(fwd)
    x = np.cross(fwd, [0, 0, 1.0]); x /= np.linalg.norm(x)
    y = np.cross(fwd, x)
    a = np.radians(roll_deg)
    x, y = np.cos(a) * x + np.sin(a) * y, -np.sin(a) * x + np.cos(a) * y
    R = np.stack([x, y, fwd])
    K = np.array([[f, 0, 960], [0, f, 540], [0, 0, 1.0]])
    return Camera(K, R, -R @ C, image_size=(1920, 1080))


def person_board(cam: Camera, xy, height, width=0.5):
    """A synthetic person: a vertical board through foot ``xy`` facing the camera.

    Returns its true box (bbox of the projected corners), its true standing point (the
    projected foot) and the board plane's unit normal (horizontal)."""
    xy = np.asarray(xy, float)
    n = xy - cam.center[:2]
    n /= np.linalg.norm(n)
    side = np.array([-n[1], n[0]])
    corners = np.array([[*(xy + s * width / 2 * side), z] for s in (-1, 1) for z in (0.0, height)])
    uv = cam.project(corners)
    box = np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])
    sp = cam.project(np.array([[xy[0], xy[1], 0.0]]))[0]
    return box, sp, n


def people_in_view(cam, rng, n, max_angle_deg=35.0):
    """Random (xy, height) of people fully inside the image of ``cam``."""
    out = []
    while len(out) < n:
        xy = rng.uniform([-10, 3], [10, 22])
        ang = np.degrees(abs(np.arctan2(xy[0], xy[1])))
        if ang > max_angle_deg:
            continue
        h = rng.uniform(1.5, 1.95)
        box, _, _ = person_board(cam, xy, h)
        if box[0] > 0 and box[1] > 0 and box[2] < 1920 and box[3] < 1080:
            out.append((xy, h))
    return out


CAM = look_at([0.0, 0.0, 3.0], [0.0, 10.0, 0.0])


@pytest.mark.parametrize("depth", ["plane", "rows"])
def test_cardboard_of_a_true_box_lies_on_the_true_vertical_plane(depth):
    """The geometry test. 'plane' is exact anywhere in the image; the reference 'rows'
    depth (constant across the box width) is exact only on the image's centre column, so it is
    checked for people within 4 degrees of the optical axis (its off-axis error is documented)."""
    rng = np.random.default_rng(1)
    people = people_in_view(CAM, rng, 30, max_angle_deg=35.0 if depth == "plane" else 4.0)
    for xy, h in people:
        box, sp, n = person_board(CAM, xy, h)
        cb = build_cardboards([CAM], box[None], [0], sp[None], rate=1.0, grid=GRID, depth=depth)
        assert cb.kept[0]
        dist = np.abs((cb.xyz[:, :2] - xy) @ n)
        assert dist.max() < 0.05, (xy, h, dist.max())
        assert abs(cb.height[0] / h - 1) < 0.05
        # the cloud spans the ground to the head (box pixels below the foot row fall under Z = 0,
        # where the pillars ignore them)
        top = cb.xyz[:, 2].max()
        assert abs(top / h - 1) < 0.05, (xy, h, top)
        above = cb.xyz[cb.xyz[:, 2] >= 0, 2]
        assert above.min() < 0.05 * h
        np.testing.assert_allclose(cb.foot[0, :2], xy, atol=1e-6)


def test_rows_depth_off_axis_leaves_the_plane_but_keeps_the_height():
    """The reference construction is not exact off-axis: a measurable, documented property."""
    xy = np.array([6.0, 9.0])  # ~34 degrees off-axis
    box, sp, n = person_board(CAM, xy, 1.75)
    cb = build_cardboards([CAM], box[None], [0], sp[None], rate=1.0, grid=GRID, depth="rows")
    dist = np.abs((cb.xyz[:, :2] - xy) @ n)
    assert dist.max() > 0.05
    assert abs(cb.height[0] / 1.75 - 1) < 0.05


def test_cardboard_with_camera_roll_plane_mode_is_exact():
    cam = look_at([2.0, -1.0, 4.0], [0.0, 12.0, 0.0], roll_deg=4.0)
    for xy, h in people_in_view(cam, np.random.default_rng(2), 10):
        box, sp, n = person_board(cam, xy, h)
        cb = build_cardboards([cam], box[None], [0], sp[None], rate=0.5, grid=GRID, depth="plane", rng=0)
        assert np.abs((cb.xyz[:, :2] - xy) @ n).max() < 0.01


def test_points_lie_on_their_pixel_rays():
    """Every point projects back into its box (the box is what was sampled)."""
    xy, h = people_in_view(CAM, np.random.default_rng(3), 1)[0]
    box, sp, _ = person_board(CAM, xy, h)
    cb = build_cardboards([CAM], box[None], [0], sp[None], rate=0.3, grid=GRID, rng=0)
    uv = CAM.project(cb.xyz.astype(np.float64))
    assert np.all(uv[:, 0] >= box[0] - 0.01) and np.all(uv[:, 0] <= box[2] + 0.01)
    assert np.all(uv[:, 1] >= box[1] - 0.01) and np.all(uv[:, 1] <= box[3] + 0.01)


def test_sample_rate_sets_the_point_count_and_seed_makes_it_deterministic():
    people = people_in_view(CAM, np.random.default_rng(4), 6)
    boxes, sps = zip(*[person_board(CAM, xy, h)[:2] for xy, h in people])
    boxes, sps = np.array(boxes), np.array(sps)
    full = build_cardboards([CAM], boxes, np.zeros(6, int), sps, rate=1.0, grid=GRID)
    part = build_cardboards([CAM], boxes, np.zeros(6, int), sps, rate=0.3, grid=GRID, rng=7)
    again = build_cardboards([CAM], boxes, np.zeros(6, int), sps, rate=0.3, grid=GRID, rng=7)
    other = build_cardboards([CAM], boxes, np.zeros(6, int), sps, rate=0.3, grid=GRID, rng=8)
    assert abs(len(part) / len(full) - 0.3) < 0.01
    np.testing.assert_array_equal(part.xyz, again.xyz)
    assert not np.array_equal(part.xyz, other.xyz)
    # no duplicate points: the sampling is stratified along each row
    assert len(np.unique(part.xyz, axis=0)) == len(part)
    # per box, the kept count follows the rate
    n_full = np.bincount(full.box, minlength=6)
    n_part = np.bincount(part.box, minlength=6)
    np.testing.assert_allclose(n_part / n_full, 0.3, atol=0.03)


def test_pitch_subsamples_the_lattice():
    xy, h = people_in_view(CAM, np.random.default_rng(5), 1)[0]
    box, sp, _ = person_board(CAM, xy, h)
    a = build_cardboards([CAM], box[None], [0], sp[None], rate=1.0, grid=GRID, pitch=1.0)
    b = build_cardboards([CAM], box[None], [0], sp[None], rate=1.0, grid=GRID, pitch=4.0)
    assert abs(len(b) / len(a) - 1 / 16) < 0.01


def test_boxes_behind_the_camera_or_outside_the_grid_are_dropped():
    xy, h = people_in_view(CAM, np.random.default_rng(6), 1)[0]
    box, sp, _ = person_board(CAM, xy, h)
    # a standing point above the horizon: its ray never meets the ground in front
    sky = np.array([sp[0], 100.0])
    small = GroundGrid((50.0, 50.0), 0.1, (10, 10))  # far away from the person
    cb = build_cardboards([CAM, CAM], np.stack([box, box, box]), [0, 1, 0],
                          np.stack([sp, sky, sp]), rate=0.2, grid=GRID, rng=0)
    assert cb.kept.tolist() == [True, False, True]
    assert set(np.unique(cb.box)) == {0, 2}
    assert np.isnan(cb.foot[1]).all()
    out = build_cardboards([CAM], box[None], [0], sp[None], rate=0.2, grid=small)
    assert not out.kept[0] and len(out) == 0


def test_rgb_is_read_at_the_point_pixels():
    xy, h = people_in_view(CAM, np.random.default_rng(7), 1)[0]
    box, sp, _ = person_board(CAM, xy, h)
    img = np.zeros((1080, 1920, 3), np.uint8)
    img[:, :, 0] = np.arange(1920) % 256
    img[:, :, 1] = (np.arange(1080) % 256)[:, None]
    cb = build_cardboards([CAM], box[None], [0], sp[None], images=[img], rate=0.5, grid=GRID, rng=0)
    uv = CAM.project(cb.xyz.astype(np.float64))
    np.testing.assert_allclose(cb.rgb[:, 0], np.floor(uv[:, 0]) % 256, atol=1.01)
    np.testing.assert_allclose(cb.rgb[:, 1], np.floor(uv[:, 1]) % 256, atol=1.01)


def test_rgb_from_a_resized_image_is_looked_up_at_scaled_pixels():
    xy, h = people_in_view(CAM, np.random.default_rng(9), 1)[0]
    box, sp, _ = person_board(CAM, xy, h)
    half = np.zeros((540, 960, 3), np.uint8)
    half[:, :, 0] = np.arange(960) % 256
    cb = build_cardboards([CAM], box[None], [0], sp[None], images=[half], rate=0.5, grid=GRID, rng=0)
    uv = CAM.project(cb.xyz.astype(np.float64))
    np.testing.assert_allclose(cb.rgb[:, 0], np.floor(uv[:, 0] / 2) % 256, atol=1.01)


def test_fixed_height_changes_the_head_and_validates_its_argument():
    xy, h = people_in_view(CAM, np.random.default_rng(8), 1)[0]
    box, sp, _ = person_board(CAM, xy, h)
    cb = build_cardboards([CAM], box[None], [0], sp[None], rate=1.0, grid=GRID, height="fixed:1.8")
    assert cb.height[0] == pytest.approx(1.8)
    assert parse_height("box") is None and parse_height("fixed:1.8") == 1.8
    for bad in ("fixed:", "tall", "fixed:9"):
        with pytest.raises(UsageError):
            parse_height(bad)
    with pytest.raises(UsageError):
        build_cardboards([CAM], box[None], [0], sp[None], rate=0.0)


def test_empty_frame_gives_an_empty_cloud():
    cb = build_cardboards([CAM], np.zeros((0, 4)), np.zeros(0, int), np.zeros((0, 2)), grid=GRID)
    assert len(cb) == 0 and cb.xyz.shape == (0, 3)


def test_real_wildtrack_boxes_make_cardboards_near_the_annotated_positions(wildtrack_root):
    from mvbench.datasets import load_dataset
    ds = load_dataset(wildtrack_root)
    a = ds.annotations(0)
    P, V = np.nonzero(~np.isnan(a.boxes[:, :, 0]))
    boxes = a.boxes[P, V]
    xy = ds.grid.pid_to_xy(a.pids[P])
    sps = np.stack([ds.cameras[v].project(np.array([[x, y, 0.0]]))[0] for (x, y), v in zip(xy, V)])
    cb = build_cardboards(ds.cameras, boxes, V, sps, rate=0.3, grid=ds.grid, rng=0)
    assert cb.kept.mean() > 0.95
    k = cb.kept
    np.testing.assert_allclose(cb.foot[k, :2], xy[k], atol=1e-6)
    # heights from the real annotated boxes: people, not poles
    assert 1.4 < np.median(cb.height[k]) < 2.1
