"""The static backdrop of the synthetic scene, ray-cast once per camera: paving, the detection
area's painted border, building facades, sky.

Pixel (row i, column j) is the ray through image point (u, v) = (j, i) (OpenCV's convention:
integer coordinates are pixel centres). A ray is ``C + t * d`` with ``d = R_eff^T K^-1 [u, v, 1]``,
so ``t`` is the camera-frame depth in metres; the z-buffer of :mod:`mvbench.synth.render`
compares ``t`` directly. The backdrop is rendered supersampled and every frame starts from a copy.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mvbench.geometry import Camera
from mvbench.synth.noise import hash01, value_noise

#: direction towards the sun (world, unit), used for diffuse shading and facade brightness
SUN = np.array([0.45, 0.30, 0.84]) / np.linalg.norm([0.45, 0.30, 0.84])
NEAR = 0.05  # metres: nothing closer to a camera is drawn


# ---- the static environment -----------------------------------------------------------------
@dataclass(frozen=True)
class Environment:
    """What does not move: the detection area (painted border), the paving, the buildings.

    ``area`` and ``walls`` are (xmin, xmax, ymin, ymax) in metres; walls are the four facades of
    a courtyard that contains every camera. ``style`` picks the paving ('slabs' like Wildtrack's
    concrete, 'cobbles' like MultiviewX's square). ``salt`` varies facades and paving tint.
    """

    area: tuple[float, float, float, float]
    walls: tuple[float, float, float, float]
    style: str = "slabs"
    salt: int = 0

    def to_dict(self) -> dict:
        return {"area_m": [float(v) for v in self.area], "walls_m": [float(v) for v in self.walls],
                "style": self.style, "salt": int(self.salt)}


def camera_rays(cam: Camera, u, v) -> np.ndarray:
    """Ray directions (N, 3) in world coordinates, scaled so that t = camera-frame depth."""
    Kinv = np.linalg.inv(cam.K)
    xn = np.stack([Kinv[0, 0] * u + Kinv[0, 1] * v + Kinv[0, 2],
                   Kinv[1, 1] * v + Kinv[1, 2], np.ones_like(u, dtype=np.float64)], axis=-1)
    return xn @ cam.R_eff  # = (R_eff^T @ xn^T)^T


def _staggered(x, y, a: float, b: float, joint: float, salt: int):
    """Running-bond tiles of a x b m (every other row shifted by half a tile): each point's
    in-tile coordinates (fu, fv) in [0, 1), a per-tile random value and the joints ``joint`` m wide."""
    row = np.floor(y / b)
    xs = x + 0.5 * a * (row % 2)
    col = np.floor(xs / a)
    fu, fv = xs / a - col, y / b - row
    gap = (np.minimum(fu, 1 - fu) * a < joint) | (np.minimum(fv, 1 - fv) * b < joint)
    return fu, fv, hash01(col, row, salt), gap


def _ground_colour(env: Environment, x, y) -> np.ndarray:
    """Paving texture (N, 3) in linear [0, 1] RGB at ground points, with the area border line."""
    s = env.salt
    if env.style == "cobbles":
        fu, fv, rnd, gap = _staggered(x, y, 0.30, 0.30, 0.012, s + 11)
        base = np.array([0.55, 0.54, 0.52]) * (0.78 + 0.34 * rnd)[:, None]
        # rounded stones: darker towards each stone's rim
        rim = np.clip(1 - 2.2 * np.maximum(np.abs(fu - 0.5), np.abs(fv - 0.5)) ** 3, 0, 1)
        col_rgb = base * (0.62 + 0.38 * rim)[:, None]
    else:
        _, _, rnd, gap = _staggered(x, y, 1.20, 0.60, 0.015, s + 7)
        col_rgb = np.array([0.66, 0.64, 0.60]) * (0.88 + 0.18 * rnd)[:, None]
    grain = value_noise(x, y, 0.11, s + 3) * 0.7 + value_noise(x, y, 1.7, s + 5) * 0.3
    col_rgb = col_rgb * (0.86 + 0.22 * grain)[:, None]
    col_rgb[gap] *= 0.55
    # the detection area's border: a painted 15 cm line just inside the extent, dashes outside
    x0, x1, y0, y1 = env.area
    dx = np.minimum(x - x0, x1 - x)
    dy = np.minimum(y - y0, y1 - y)
    inside = (dx >= 0) & (dy >= 0)
    d_edge = np.where(inside, np.minimum(dx, dy), 0.0)
    line = inside & (d_edge < 0.15)
    paint = np.array([0.95, 0.80, 0.15])
    col_rgb[line] = paint * (0.85 + 0.15 * grain[line, None])
    # a faint tint over the area so that it reads as a zone from far away
    col_rgb[inside & ~line] *= np.array([1.02, 1.0, 0.96])
    return col_rgb


def _facade(env: Environment, wall: int, s, z) -> np.ndarray:
    """Building facade colour (N, 3) at horizontal coordinate ``s`` (m along the wall) and height z."""
    salt = env.salt * 31 + wall * 101
    seg = np.floor(s / 9.0)
    rnd = hash01(seg, salt)
    palette = np.array([[0.70, 0.62, 0.52], [0.58, 0.60, 0.62], [0.75, 0.70, 0.60],
                        [0.55, 0.45, 0.40], [0.80, 0.78, 0.72], [0.50, 0.55, 0.50]])
    base = palette[(rnd * len(palette)).astype(int) % len(palette)]
    base = base * (0.9 + 0.2 * hash01(seg, salt + 1))[:, None]
    out = base.copy()
    # windows: 1.3 m wide every 2.4 m, 1.6 m tall per 3.2 m floor, above a 3.6 m ground floor
    fs = s / 2.4 - np.floor(s / 2.4)
    upper = z > 3.6
    fz = np.where(upper, (z - 3.6) / 3.2 - np.floor((z - 3.6) / 3.2), 0.0)
    win = upper & (fs > 0.22) & (fs < 0.78) & (fz > 0.25) & (fz < 0.75)
    glass = np.array([0.22, 0.27, 0.33]) * (0.8 + 0.5 * hash01(np.floor(s / 2.4), np.floor((z - 3.6) / 3.2), salt + 2))[:, None]
    out[win] = glass[win]
    # ground floor: shop windows and a dark plinth
    shop = (z > 0.5) & (z < 2.9) & (fs > 0.1) & (fs < 0.9) & (np.floor(s / 2.4) % 3 != 0)
    out[shop] = np.array([0.18, 0.2, 0.22]) + 0.1 * hash01(np.floor(s / 2.4), salt + 3)[shop, None]
    out[z < 0.4] = base[z < 0.4] * 0.55
    # floor ledges
    ledge = upper & (fz < 0.06)
    out[ledge] = base[ledge] * 1.12
    return np.clip(out, 0, 1)


def _wall_height(env: Environment, wall: int, s) -> np.ndarray:
    seg = np.floor(s / 9.0)
    return 9.0 + 9.0 * hash01(seg, env.salt * 31 + wall * 101 + 9)


def _sky(d) -> np.ndarray:
    elev = d[:, 2] / np.linalg.norm(d, axis=1)
    t = np.clip(elev / 0.6, 0, 1)[:, None]
    return (1 - t) * np.array([0.80, 0.86, 0.92]) + t * np.array([0.42, 0.60, 0.85])


def _cast_backdrop(env: Environment, C, d, colour: bool = True):
    """(rgb (N,3) or None, depth t (N,), ground xy (N,2) NaN off-ground) for rays C + t d."""
    n = len(d)
    t = np.full(n, np.inf)
    kind = np.zeros(n, np.int8)  # 0 sky, 1..4 walls, 5 ground
    with np.errstate(divide="ignore", invalid="ignore"):
        tg = np.where(d[:, 2] < 0, -C[2] / d[:, 2], np.inf)
    t = np.minimum(t, tg)
    kind[np.isfinite(tg)] = 5
    wx0, wx1, wy0, wy1 = env.walls
    wall_s = {}
    for w, (axis, val) in enumerate(((0, wx0), (0, wx1), (1, wy0), (1, wy1)), start=1):
        with np.errstate(divide="ignore", invalid="ignore"):
            tw = (val - C[axis]) / d[:, axis]
        ok = tw > NEAR
        ok &= tw < t
        idx = np.flatnonzero(ok)
        s_w = C[1 - axis] + tw[idx] * d[idx, 1 - axis]
        z_w = C[2] + tw[idx] * d[idx, 2]
        good = (z_w >= 0) & (z_w <= _wall_height(env, w, s_w))
        idx = idx[good]
        t[idx] = tw[idx]
        kind[idx] = w
        wall_s[w] = (idx, s_w[good], z_w[good])
    g = np.flatnonzero(kind == 5)
    xy = np.full((n, 2), np.nan)
    xy[g, 0] = C[0] + t[g] * d[g, 0]
    xy[g, 1] = C[1] + t[g] * d[g, 1]
    if not colour:
        return None, t, xy
    rgb = _sky(d)
    rgb[g] = _ground_colour(env, xy[g, 0], xy[g, 1])
    normals = {1: (1, 0, 0), 2: (-1, 0, 0), 3: (0, 1, 0), 4: (0, -1, 0)}
    for w in range(1, 5):
        idx, s_w, z_w = wall_s[w]
        keep = kind[idx] == w  # a later wall or nothing may not override; kind says who won
        idx, s_w, z_w = idx[keep], s_w[keep], z_w[keep]
        if len(idx):
            shade = 0.72 + 0.35 * max(0.0, float(np.dot(normals[w], SUN)))
            rgb[idx] = _facade(env, w, s_w, z_w) * shade
    return rgb, t, xy


def render_backdrop(cam: Camera, env: Environment, supersample: int = 2, chunk_rows: int = 64):
    """The static image of a camera: rgb (H, W, 3) float32 in [0, 1], depth (H, W) float32 (inf =
    sky), ground xy (H, W, 2) float32 (NaN where the pixel does not see the ground).

    Colour is the mean of ``supersample``² rays per pixel (so the paving does not alias); depth
    and ground xy belong to the pixel-centre ray.
    """
    w, h = cam.image_size
    C = cam.center
    rgb = np.empty((h, w, 3), np.float32)
    depth = np.empty((h, w), np.float32)
    gxy = np.empty((h, w, 2), np.float32)
    ss = max(1, int(supersample))
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    cols = np.arange(w, dtype=np.float64)
    for r0 in range(0, h, chunk_rows):
        rows = np.arange(r0, min(h, r0 + chunk_rows), dtype=np.float64)
        vv, uu = np.meshgrid(rows, cols, indexing="ij")
        uu, vv = uu.ravel(), vv.ravel()
        n = len(rows)
        c, t, xy = _cast_backdrop(env, C, camera_rays(cam, uu, vv), colour=ss == 1)
        depth[r0:r0 + n] = t.reshape(n, w)
        gxy[r0:r0 + n] = xy.reshape(n, w, 2)
        if ss == 1:
            rgb[r0:r0 + n] = c.reshape(n, w, 3)
            continue
        acc = np.zeros((n * w, 3))
        for oy in offs:
            for ox in offs:
                acc += _cast_backdrop(env, C, camera_rays(cam, uu + ox, vv + oy))[0]
        rgb[r0:r0 + n] = (acc / ss ** 2).reshape(n, w, 3)
    return rgb, depth, gxy

