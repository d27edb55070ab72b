"""One camera model for every dataset: pinhole + OpenCV distortion, world->camera R, t in metres.

Conventions: world points are metres in the dataset's world frame, Z up, ground at Z = 0.
``Xc = s * (R @ Xw + t)`` where ``s = depth_sign`` is +1 for cameras that look along +z (OpenCV)
and -1 for calibrations released with the opposite depth sign (MultiviewX): the released R, t are
kept as read, and every computation uses the effective, positive-depth form. Points behind a
camera project to NaN and are reported through masks, never mirrored.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


def rodrigues(rvec) -> np.ndarray:
    """Rotation vector (3,) -> rotation matrix (3, 3) (same result as cv2.Rodrigues)."""
    r = np.asarray(rvec, dtype=np.float64).reshape(3)
    theta = float(np.linalg.norm(r))
    if theta < 1e-15:
        return np.eye(3)
    k = r / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * kx + (1 - np.cos(theta)) * (kx @ kx)


def rotation_to_rvec(R) -> np.ndarray:
    """Rotation matrix (3, 3) -> rotation vector (3,)."""
    R = np.asarray(R, dtype=np.float64)
    cos = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    theta = np.arccos(cos)
    if theta < 1e-12:
        return np.zeros(3)
    if np.pi - theta < 1e-6:  # near 180 degrees: axis from the symmetric part
        B = (R + np.eye(3)) / 2
        axis = np.sqrt(np.clip(np.diag(B), 0, None))
        i = int(np.argmax(axis))
        axis = B[i] / np.sqrt(B[i, i])
        return axis / np.linalg.norm(axis) * theta
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * np.sin(theta))
    return w * theta


def look_rotation(forward, roll: float = 0.0) -> np.ndarray:
    """World->camera rotation (3, 3) of a camera looking along ``forward`` (world, any length),
    image x to the right, y down (OpenCV), turned by ``roll`` radians about the viewing axis."""
    fwd = np.asarray(forward, dtype=np.float64)
    fwd = fwd / np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    if roll:
        cr, sr = np.cos(roll), np.sin(roll)
        right, down = cr * right + sr * down, -sr * right + cr * down
    return np.stack([right, down, fwd])


def _pad_dist(dist) -> np.ndarray:
    d = np.zeros(8)
    dist = np.asarray(dist if dist is not None else [], dtype=np.float64).ravel()
    d[: min(len(dist), 8)] = dist[:8]
    return d


@dataclass
class Camera:
    """A calibrated camera. K (3,3) pixels; dist OpenCV (k1 k2 p1 p2 [k3 [k4 k5 k6]]);
    R (3,3), t (3,) world->camera in metres; image_size (width, height) in pixels."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    image_size: tuple[int, int] = (1920, 1080)
    name: str = ""
    depth_sign: int = 1

    def __post_init__(self):
        self.K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        self.R = np.asarray(self.R, dtype=np.float64).reshape(3, 3)
        self.t = np.asarray(self.t, dtype=np.float64).reshape(3)
        self.dist = np.asarray(self.dist, dtype=np.float64).ravel()
        self.image_size = (int(self.image_size[0]), int(self.image_size[1]))
        self._d8 = _pad_dist(self.dist)

    # ---- construction --------------------------------------------------------------
    @classmethod
    def look_at(cls, centre, target, f: float = 1000.0, image_size=(1920, 1080), roll: float = 0.0,
                **kw) -> "Camera":
        """A distortion-free camera at ``centre`` (m) looking at ``target`` (m), focal ``f`` px,
        principal point at the image centre."""
        c = np.asarray(centre, dtype=np.float64)
        R = look_rotation(np.asarray(target, dtype=np.float64) - c, roll)
        w, h = image_size
        K = np.array([[f, 0.0, w / 2], [0.0, f, h / 2], [0.0, 0.0, 1.0]])
        return cls(K=K, R=R, t=-R @ c, image_size=image_size, **kw)

    @property
    def rvec(self) -> np.ndarray:
        return rotation_to_rvec(self.R)

    def with_(self, **changes) -> "Camera":
        """A copy with some fields replaced (e.g. ``cam.with_(dist=np.zeros(5))``)."""
        return replace(self, **changes)

    def scaled(self, factor: float) -> "Camera":
        """The same camera for images resized by ``factor``."""
        K = self.K.copy()
        K[:2] *= factor
        w, h = self.image_size
        return self.with_(K=K, image_size=(round(w * factor), round(h * factor)))

    # ---- effective extrinsics ------------------------------------------------------
    @property
    def R_eff(self) -> np.ndarray:
        return self.depth_sign * self.R

    @property
    def t_eff(self) -> np.ndarray:
        return self.depth_sign * self.t

    @property
    def center(self) -> np.ndarray:
        """Camera centre in world metres (independent of the depth sign)."""
        return -self.R.T @ self.t

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self._d8 != 0))

    @property
    def P(self) -> np.ndarray:
        """3x4 projection matrix (undistorted pinhole) in effective form."""
        return self.K @ np.hstack([self.R_eff, self.t_eff[:, None]])

    def ground_homography(self) -> np.ndarray:
        """3x3 H with pixel ~ H @ (X, Y, 1) for ground points (Z = 0), distortion ignored."""
        return self.P[:, [0, 1, 3]]

    # ---- projection ----------------------------------------------------------------
    def to_camera(self, points_world) -> np.ndarray:
        """World points (N, 3) -> camera-frame points (N, 3) with depth > 0 in front."""
        X = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
        return X @ self.R_eff.T + self.t_eff

    def depth(self, points_world) -> np.ndarray:
        """Camera-frame z (metres) of world points; > 0 in front of the camera."""
        return self.to_camera(points_world)[:, 2]

    def distort(self, xn) -> np.ndarray:
        """Normalised image coordinates (N, 2) -> distorted normalised coordinates."""
        k1, k2, p1, p2, k3, k4, k5, k6 = self._d8
        x, y = xn[:, 0], xn[:, 1]
        r2 = x * x + y * y
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.stack([xd, yd], axis=1)

    def undistort(self, xd, iterations: int = 20) -> np.ndarray:
        """Inverse of :meth:`distort` by fixed-point iteration (as cv2.undistortPoints)."""
        if not self.has_distortion:
            return xd
        k1, k2, p1, p2, k3, k4, k5, k6 = self._d8
        x = xd.copy()
        for _ in range(iterations):
            xx, yy = x[:, 0], x[:, 1]
            r2 = xx * xx + yy * yy
            icdist = (1 + r2 * (k4 + r2 * (k5 + r2 * k6))) / (1 + r2 * (k1 + r2 * (k2 + r2 * k3)))
            dx = 2 * p1 * xx * yy + p2 * (r2 + 2 * xx * xx)
            dy = p1 * (r2 + 2 * yy * yy) + 2 * p2 * xx * yy
            x = np.stack([(xd[:, 0] - dx) * icdist, (xd[:, 1] - dy) * icdist], axis=1)
        return x

    def project(self, points_world, distort: bool = True, return_mask: bool = False):
        """World points (N, 3) metres -> pixels (N, 2); NaN where a point is not in front.

        With ``return_mask`` also returns the boolean in-front mask (N,).
        """
        Xc = self.to_camera(points_world)
        front = Xc[:, 2] > 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            xn = Xc[:, :2] / Xc[:, 2:3]
        if distort and self.has_distortion:
            xn = self.distort(xn)
        uv = xn @ self.K[:2, :2].T + self.K[:2, 2]
        uv[~front] = np.nan
        return (uv, front) if return_mask else uv

    def in_image(self, uv, margin: float = 0.0) -> np.ndarray:
        """Pixels (N, 2) inside the image (NaN counts as outside)."""
        w, h = self.image_size
        u, v = uv[:, 0], uv[:, 1]
        with np.errstate(invalid="ignore"):
            return (u >= -margin) & (u < w + margin) & (v >= -margin) & (v < h + margin)

    # ---- back-projection -----------------------------------------------------------
    def rays(self, pixels, distort: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) -> (origin (3,), unit directions (N, 3)) in world metres."""
        uv = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
        Kinv = np.linalg.inv(self.K)
        xn = uv @ Kinv[:2, :2].T + Kinv[:2, 2]
        if distort and self.has_distortion:
            xn = self.undistort(xn)
        dc = np.hstack([xn, np.ones((len(xn), 1))])
        d = dc @ self.R_eff  # R_eff.T @ dc for each row
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return self.center, d

    def ground_points(self, pixels, z: float = 0.0, distort: bool = True, return_mask: bool = False):
        """Pixels (N, 2) -> world points (N, 3) where their rays meet the plane Z = z.

        Rays that are parallel to the plane or meet it behind the camera give NaN (mask False).
        """
        o, d = self.rays(pixels, distort)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (z - o[2]) / d[:, 2]
        ok = np.isfinite(s) & (s > 0)
        P = o + s[:, None] * d
        P[~ok] = np.nan
        return (P, ok) if return_mask else P

    def vertical_plane_points(self, pixels, foot_xy, distort: bool = True, return_mask: bool = False):
        """Pixels (N, 2) -> world points on the vertical plane through ground point foot_xy (N, 2).

        The plane faces the camera: it contains the foot point and the vertical, with its normal
        along the horizontal direction from the camera centre to the foot. Used for head height.
        """
        o, d = self.rays(pixels, distort)
        foot = np.asarray(foot_xy, dtype=np.float64).reshape(-1, 2)
        n = foot - o[:2]
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        denom = np.einsum("ij,ij->i", d[:, :2], n)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.einsum("ij,ij->i", foot - o[:2], n) / denom
        ok = np.isfinite(s) & (s > 0)
        P = o + s[:, None] * d
        P[~ok] = np.nan
        return (P, ok) if return_mask else P


def camera_problem(cam: "Camera") -> str | None:
    """What makes ``cam`` unusable (None when fine): non-finite K, R, t or distortion, a focal
    length that is not positive, or a singular R."""
    for name, a in (("K", cam.K), ("R", cam.R), ("t", cam.t), ("distortion", cam.dist)):
        if not np.isfinite(a).all():
            return f"{name} has non-finite values"
    if not (cam.K[0, 0] > 0 and cam.K[1, 1] > 0):
        return f"focal lengths fx={cam.K[0, 0]:g}, fy={cam.K[1, 1]:g} must be positive"
    if abs(np.linalg.det(cam.R)) < 1e-9:
        return "R is singular (not a rotation)"
    return None


def detect_depth_sign(K, R, t, image_size, grid) -> int:
    """+1 or -1: the sign under which the detection area's visible points lie in front.

    Samples the grid's area; counts sample points that project inside the image under each sign
    (one projection serves both: flipping the sign negates the camera frame, so the pixels stay
    and only which side is in front changes).
    """
    key = (np.asarray(K, np.float64).tobytes(), np.asarray(R, np.float64).tobytes(),
           np.asarray(t, np.float64).tobytes(), tuple(image_size), tuple(grid.extent))
    if key not in _SIGNS:
        if len(_SIGNS) >= 512:
            _SIGNS.clear()
        _SIGNS[key] = _depth_sign(K, R, t, image_size, grid)
    return _SIGNS[key]


#: detect_depth_sign's answers by its inputs (a collection's sequences share their rigs)
_SIGNS: dict = {}


def _depth_sign(K, R, t, image_size, grid) -> int:
    x0, x1, y0, y1 = grid.extent
    gx, gy = np.meshgrid(np.linspace(x0, x1, 41), np.linspace(y0, y1, 41))
    pts = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=1)
    cam = Camera(K=K, R=R, t=t, image_size=image_size, depth_sign=1)
    xc = cam.to_camera(pts)
    z = xc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xn = xc[:, :2] / xc[:, 2:3]
    inside = cam.in_image(xn @ cam.K[:2, :2].T + cam.K[:2, 2])
    counts = {s: int((inside & (s * z > 1e-9)).sum()) for s in (1, -1)}
    return 1 if counts[1] >= counts[-1] else -1
