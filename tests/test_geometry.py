import numpy as np
import pytest

from mvbench.geometry import Camera, rodrigues, rotation_to_rvec

cv2 = pytest.importorskip("cv2")


def _camera(dist=None, sign=1):
    K = np.array([[1000.0, 0, 960], [0, 990, 540], [0, 0, 1]])
    # looking at the origin from (8, -6, 3)
    c = np.array([8.0, -6.0, 3.0])
    fwd = -c / np.linalg.norm(c)
    right = np.cross(fwd, [0, 0, 1.0]); right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    R = np.stack([right, down, fwd])
    return Camera(K=K, R=sign * R, t=-(sign * R) @ c, dist=np.zeros(5) if dist is None else dist, depth_sign=sign)


def test_rodrigues_matches_opencv_both_ways():
    rng = np.random.default_rng(0)
    for r in rng.normal(size=(20, 3)):
        assert np.allclose(rodrigues(r), cv2.Rodrigues(r)[0], atol=1e-12)
        assert np.allclose(rodrigues(rotation_to_rvec(rodrigues(r))), rodrigues(r), atol=1e-9)


@pytest.mark.parametrize("dist", [None, np.array([-0.3, 0.1, 0.001, -0.002, -0.02])])
def test_project_matches_cv2_projectPoints(dist):
    cam = _camera(dist)
    pts = np.random.default_rng(1).uniform([-3, -3, 0], [3, 3, 2], size=(200, 3))
    ref = cv2.projectPoints(pts, cam.rvec, cam.t, cam.K, cam.dist)[0].reshape(-1, 2)
    assert np.allclose(cam.project(pts), ref, atol=1e-6)


def test_points_behind_the_camera_are_nan_and_flagged_not_mirrored():
    cam = _camera()
    behind = cam.center + (cam.center - np.zeros(3))  # further away, opposite side of the camera
    uv, front = cam.project(np.stack([np.zeros(3), behind]), return_mask=True)
    assert front.tolist() == [True, False]
    assert np.isfinite(uv[0]).all() and np.isnan(uv[1]).all()


@pytest.mark.parametrize("dist", [None, np.array([-0.3, 0.1, 0.001, -0.002, -0.02])])
def test_ground_points_invert_projection(dist):
    cam = _camera(dist)
    pts = np.c_[np.random.default_rng(2).uniform(-3, 3, size=(100, 2)), np.zeros(100)]
    back = cam.ground_points(cam.project(pts))
    assert np.allclose(back, pts, atol=1e-6)


def test_sky_pixels_do_not_hit_the_ground():
    cam = _camera()
    P, ok = cam.ground_points(np.array([[960.0, -2000.0]]), return_mask=True)
    assert not ok[0] and np.isnan(P).all()


def test_vertical_plane_recovers_head_height():
    cam = _camera()
    foot = np.array([[1.0, 0.5]])
    head = np.array([[1.0, 0.5, 1.8]])
    P = cam.vertical_plane_points(cam.project(head), foot)
    assert np.allclose(P, head, atol=1e-9)


def test_negative_depth_sign_projects_like_the_positive_camera():
    pos, neg = _camera(sign=1), _camera(sign=-1)
    pts = np.c_[np.random.default_rng(3).uniform(-2, 2, size=(50, 2)), np.zeros(50)]
    assert np.allclose(pos.project(pts), neg.project(pts))
    assert np.allclose(neg.ground_points(neg.project(pts)), pts, atol=1e-9)
    assert np.allclose(pos.center, neg.center)


def test_homography_maps_ground_points():
    cam = _camera()
    pts = np.c_[np.random.default_rng(4).uniform(-2, 2, size=(30, 2)), np.zeros(30)]
    h = np.c_[pts[:, :2], np.ones(30)] @ cam.ground_homography().T
    assert np.allclose(h[:, :2] / h[:, 2:], cam.project(pts), atol=1e-8)


def test_look_at_centres_the_target_and_keeps_the_horizon_level():
    cam = Camera.look_at((8.0, -6.0, 3.0), (1.0, 2.0, 0.0), f=900.0, image_size=(640, 480))
    assert np.allclose(cam.project(np.array([[1.0, 2.0, 0.0]])), [[320, 240]], atol=1e-9)
    assert np.allclose(cam.center, [8, -6, 3]) and abs(np.linalg.det(cam.R) - 1) < 1e-12
    assert abs(cam.R[0, 2]) < 1e-12  # image x axis is horizontal


def test_depth_sign_is_the_sign_that_sees_more_of_the_area():
    """detect_depth_sign (one projection for both signs) against its definition: project the
    area's 41 x 41 samples under each sign and keep the one with more points in the image."""
    from mvbench.geometry import detect_depth_sign
    from mvbench.grid import WILDTRACK_GRID

    rng = np.random.default_rng(11)
    x0, x1, y0, y1 = WILDTRACK_GRID.extent
    gx, gy = np.meshgrid(np.linspace(x0, x1, 41), np.linspace(y0, y1, 41))
    pts = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    signs = []
    for _ in range(500):
        K = np.array([[rng.uniform(200, 2000), 0, rng.uniform(0, 1920)],
                      [0, rng.uniform(200, 2000), rng.uniform(0, 1080)], [0, 0, 1]])
        R, t = rodrigues(rng.normal(0, 2, 3)), rng.normal(0, 20, 3)
        cams = {s: Camera(K=K, R=R, t=t, image_size=(1920, 1080), depth_sign=s) for s in (1, -1)}
        seen = {s: int(c.in_image(c.project(pts, distort=False)).sum()) for s, c in cams.items()}
        want = 1 if seen[1] >= seen[-1] else -1
        assert detect_depth_sign(K, R, t, (1920, 1080), WILDTRACK_GRID) == want
        signs.append(want)
    assert signs.count(1) > 50 and signs.count(-1) > 50       # both signs are exercised
