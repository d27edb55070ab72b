"""Vectorised numpy ray casting of the synthetic scene's people over a camera's backdrop, z-buffered.

People (:mod:`mvbench.synth.bodies`) are cast only inside each body part's projected bounding
box, all people of a frame at once, over the static backdrop of :mod:`mvbench.synth.backdrop`
(rays and depth conventions are described there). OpenCV is used only for the final blur
(``finish_image``) and is imported there.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mvbench.geometry import Camera
from mvbench.synth.backdrop import NEAR, SUN, Environment, camera_rays, render_backdrop  # noqa: F401 (re-exported)
from mvbench.synth.bodies import (ELLIPSOIDS, N_PRIM, Appearance, Bodies, shade_people,  # noqa: F401
                                  primitives, random_appearance)


def _project_rects(cam: Camera, pts: np.ndarray, margin: int = 1) -> np.ndarray:
    """Pixel rectangles (M, 4) [c0, r0, c1, r1) around the projections of the convex hulls of
    point sets (M, K, 3), clipped to the image; empty where every point is behind the camera.

    A hull that crosses the near plane (depth NEAR) is cut by it: the points where segments
    between front and back points meet the plane join the front points.
    """
    w, h = cam.image_size
    M, K = pts.shape[:2]
    Xc = cam.to_camera(pts.reshape(-1, 3)).reshape(M, K, 3)
    z = Xc[..., 2]
    front = z > NEAR
    any_front = front.any(1)
    straddle = any_front & ~front.all(1)
    if straddle.any():
        S = Xc[straddle]
        zs = S[..., 2]
        a, b = S[:, :, None, :], S[:, None, :, :]
        za, zb = zs[:, :, None], zs[:, None, :]
        cross = (za > NEAR) & (zb <= NEAR)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(cross, (NEAR * 1.0001 - za) / (zb - za), 0.0)
        ipts = a + s[..., None] * (b - a)
        ipts = np.where(cross[..., None], ipts, np.nan).reshape(len(S), K * K, 3)
        extra = np.full((M, K * K, 3), np.nan)
        extra[straddle] = ipts
        Xc = np.concatenate([np.where(front[..., None], Xc, np.nan), extra], axis=1)
    else:
        Xc = np.where(front[..., None], Xc, np.nan)
    z = Xc[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cam.K[0, 0] * Xc[..., 0] / z + cam.K[0, 1] * Xc[..., 1] / z + cam.K[0, 2]
        v = cam.K[1, 1] * Xc[..., 1] / z + cam.K[1, 2]
    big = 1e7
    u = np.clip(np.nan_to_num(u, nan=np.nan), -big, big)
    v = np.clip(v, -big, big)
    with np.errstate(invalid="ignore"):
        umin, umax = np.nanmin(np.where(any_front[:, None], u, 0), 1), np.nanmax(np.where(any_front[:, None], u, 0), 1)
        vmin, vmax = np.nanmin(np.where(any_front[:, None], v, 0), 1), np.nanmax(np.where(any_front[:, None], v, 0), 1)
    c0 = np.floor(umin) - margin
    c1 = np.ceil(umax) + margin + 1
    r0 = np.floor(vmin) - margin
    r1 = np.ceil(vmax) + margin + 1
    rects = np.stack([np.clip(c0, 0, w), np.clip(r0, 0, h), np.clip(c1, 0, w), np.clip(r1, 0, h)], 1)
    rects[~any_front] = 0
    return rects.astype(np.int64)


def _rect_pixels(rects: np.ndarray):
    """All pixels of many rectangles at once: (rows, cols, owner) with owner = rectangle index."""
    wd = np.clip(rects[:, 2] - rects[:, 0], 0, None)
    ht = np.clip(rects[:, 3] - rects[:, 1], 0, None)
    n = wd * ht
    total = int(n.sum())
    owner = np.repeat(np.arange(len(rects)), n)
    start = np.cumsum(n) - n
    local = np.arange(total) - start[owner]
    wo = wd[owner]
    return rects[owner, 1] + local // wo, rects[owner, 0] + local % wo, owner


def primitive_rects(cam: Camera, prim: dict) -> np.ndarray:
    """Pixel rectangles (P, N_PRIM, 4) around each body part's axis-aligned bounding box."""
    ef, el = prim["ef"], prim["el"]
    al, af = prim["al"], prim["af"]
    ex = np.sqrt((al * el[:, None, 0]) ** 2 + (af * ef[:, None, 0]) ** 2) * 1.001 + 1e-3
    ey = np.sqrt((al * el[:, None, 1]) ** 2 + (af * ef[:, None, 1]) ** 2) * 1.001 + 1e-3
    zlo, zhi = prim["z0"].copy(), prim["z1"].copy()
    for e in ELLIPSOIDS:
        zlo[:, e], zhi[:, e] = prim["z0"][:, e] - prim["z1"][:, e], prim["z0"][:, e] + prim["z1"][:, e]
    sx = np.array([-1, 1, -1, 1, -1, 1, -1, 1])
    sy = np.array([-1, -1, 1, 1, -1, -1, 1, 1])
    top = np.array([0, 0, 0, 0, 1, 1, 1, 1], bool)
    P = ef.shape[0]
    pts = np.empty((P, N_PRIM, 8, 3))
    pts[..., 0] = prim["cx"][..., None] + ex[..., None] * sx
    pts[..., 1] = prim["cy"][..., None] + ey[..., None] * sy
    pts[..., 2] = np.where(top, zhi[..., None] + 1e-3, zlo[..., None] - 1e-3)
    return _project_rects(cam, pts.reshape(P * N_PRIM, 8, 3)).reshape(P, N_PRIM, 4)


def _cylinders(oz, ol, of, dl, df, dz, ia, ib, z0, z1):
    """Nearest hit t (N,) of rays with capped upright elliptic cylinders (inf where missed) and
    the surface code (0 side, 1 top cap, 2 bottom cap). ``ol, of`` (oz) are the camera centre in
    the part's horizontal frame (height), ``dl, df, dz`` the ray in it; ia, ib = 1 / semi-axes²."""
    A = dl * dl * ia + df * df * ib
    B = 2 * (ol * dl * ia + of * df * ib)
    Cc = ol * ol * ia + of * of * ib - 1
    disc = B * B - 4 * A * Cc
    with np.errstate(invalid="ignore", divide="ignore"):
        ts = (-B - np.sqrt(disc)) / (2 * A)
    zs = oz + ts * dz
    side = (disc >= 0) & (ts > NEAR) & (zs >= z0) & (zs <= z1)
    t = np.where(side, ts, np.inf)
    surf = np.zeros(len(t), np.int8)
    with np.errstate(invalid="ignore", divide="ignore"):
        for code, zc, going in ((1, z1, dz < 0), (2, z0, dz > 0)):
            tc = (zc - oz) / dz
            lc, fc = ol + tc * dl, of + tc * df
            cap = going & (tc > NEAR) & (lc * lc * ia + fc * fc * ib <= 1) & (tc < t)
            t = np.where(cap, tc, t)
            surf = np.where(cap, code, surf).astype(np.int8)
    return t, surf


def _ellipsoid(og, ol, of, dl, df, dg):
    """Nearest hit t of rays with unit spheres in scaled coordinates (inf where missed)."""
    A = dl * dl + df * df + dg * dg
    B = 2 * (ol * dl + of * df + og * dg)
    Cc = ol * ol + of * of + og * og - 1
    disc = B * B - 4 * A * Cc
    with np.errstate(invalid="ignore"):
        t = (-B - np.sqrt(disc)) / (2 * A)
    return np.where((disc >= 0) & (t > NEAR), t, np.inf)


@dataclass
class ViewRender:
    """One frame in one camera. rgb (H, W, 3) float32 linear; ids (H, W) int32 (person id + 1,
    0 = no person); per person P: in_image / visible pixel counts, full (amodal, inside the
    image) and visible boxes [xmin, ymin, xmax, ymax] (inclusive pixel indices, -1 when empty),
    and whether the silhouette touches the image border."""

    rgb: np.ndarray
    ids: np.ndarray
    n_in_image: np.ndarray
    n_visible: np.ndarray
    box_full: np.ndarray
    box_visible: np.ndarray
    cut: np.ndarray


def _boxes_of(pidx, cols, rows, P):
    box = np.full((P, 4), -1, np.int64)
    if len(pidx):
        big = np.iinfo(np.int64).max
        mn_c = np.full(P, big)
        mn_r = np.full(P, big)
        mx_c = np.full(P, -1)
        mx_r = np.full(P, -1)
        np.minimum.at(mn_c, pidx, cols)
        np.minimum.at(mn_r, pidx, rows)
        np.maximum.at(mx_c, pidx, cols)
        np.maximum.at(mx_r, pidx, rows)
        ok = mx_c >= 0
        box[ok] = np.stack([mn_c, mn_r, mx_c, mx_r], 1)[ok]
    return box


@dataclass
class _Hits:
    """Ray hits of one frame's body parts: per candidate pixel its row, column, person, part, ray
    direction d, depth t (inf = missed) and surface code (see _cylinders); prim in float32."""

    rows: np.ndarray
    cols: np.ndarray
    pidx: np.ndarray
    k: np.ndarray
    d: np.ndarray
    t: np.ndarray
    surf: np.ndarray
    prim: dict


def _cast_people(cam: Camera, prim: dict) -> _Hits:
    """Cast every body part inside its own projected box (``prim``: see primitives)."""
    P = prim["cx"].shape[0]
    rects = primitive_rects(cam, prim).reshape(P * N_PRIM, 4)
    rows, cols, owner = _rect_pixels(rects)
    pidx, k = owner // N_PRIM, owner % N_PRIM
    o = cam.center
    # float32 for the per-candidate arithmetic: depth error ~1e-7 relative, far below a pixel
    d = camera_rays(cam, cols.astype(np.float32), rows.astype(np.float32)).astype(np.float32)
    prim = {key: val.astype(np.float32) for key, val in prim.items()}
    ef, el = prim["ef"], prim["el"]
    # the camera centre in every part's frame: one number per (person, part)
    ox, oy = o[0] - prim["cx"], o[1] - prim["cy"]
    OL = ox * el[:, None, 0] + oy * el[:, None, 1]
    OF = ox * ef[:, None, 0] + oy * ef[:, None, 1]
    dl = d[:, 0] * el[pidx, 0] + d[:, 1] * el[pidx, 1]
    df = d[:, 0] * ef[pidx, 0] + d[:, 1] * ef[pidx, 1]
    t = np.full(len(owner), np.inf, np.float32)
    surf = np.zeros(len(owner), np.int8)
    is_ell = np.isin(k, ELLIPSOIDS)
    cyl = np.flatnonzero(~is_ell)
    if len(cyl):
        pc, kc = pidx[cyl], k[cyl]
        al, af = prim["al"][pc, kc], prim["af"][pc, kc]
        t[cyl], surf[cyl] = _cylinders(o[2], OL[pc, kc], OF[pc, kc], dl[cyl], df[cyl], d[cyl, 2],
                                       1.0 / (al * al), 1.0 / (af * af), prim["z0"][pc, kc], prim["z1"][pc, kc])
    hd = np.flatnonzero(is_ell)
    if len(hd):
        ph, kh = pidx[hd], k[hd]
        al, af, ac = prim["al"][ph, kh], prim["af"][ph, kh], prim["z1"][ph, kh]
        t[hd] = _ellipsoid((o[2] - prim["z0"][ph, kh]) / ac, OL[ph, kh] / al, OF[ph, kh] / af,
                           dl[hd] / al, df[hd] / af, d[hd, 2] / ac)
    return _Hits(rows, cols, pidx, k, d, t, surf, prim)


def _zbuffer(hits: _Hits, P: int, w: int, bg_depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(silhouettes, winners): indices into ``hits`` of each person's nearest hit per pixel, and of
    the hit that owns each pixel (the nearest person, and only when nearer than the backdrop)."""
    t = hits.t
    hi = np.flatnonzero(np.isfinite(t))
    flat = hits.rows * w + hits.cols
    # one sort orders the hits by (pixel, person, depth): key = pixel * P + person, plus the depth
    # scaled into [0, 1) (float64 keeps ~30 bits of depth next to a 22-bit key)
    th = t[hi].astype(np.float64)
    pair = flat[hi] * P + hits.pidx[hi]
    order = np.argsort(pair + th / (float(th.max()) + 1.0), kind="stable") if len(hi) else hi
    pair_s = pair[order]
    first = np.ones(len(order), bool)
    first[1:] = pair_s[1:] != pair_s[:-1]
    pf = hi[order[first]]  # each person's nearest hit per pixel: the silhouettes
    # the nearest person per pixel, then against the backdrop (z-buffer)
    fl = flat[pf]
    starts = np.flatnonzero(np.r_[True, fl[1:] != fl[:-1]]) if len(pf) else np.zeros(0, np.int64)
    tmin = np.minimum.reduceat(t[pf], starts) if len(pf) else t[:0]
    group = np.cumsum(np.r_[False, fl[1:] != fl[:-1]]) if len(pf) else np.zeros(0, np.int64)
    mins = np.flatnonzero(t[pf] == tmin[group])
    gm = group[mins]
    cand = pf[mins[np.r_[True, gm[1:] != gm[:-1]]]] if len(mins) else pf[:0]  # a tie: the first person
    win = cand[t[cand] < bg_depth.ravel()[flat[cand]]]
    return pf, win


def render_view(cam: Camera, b: Bodies, backdrop, shadows: bool = True) -> ViewRender:
    """Ray-cast the people of one frame over a camera's backdrop (see render_backdrop).

    Each body part is cast only inside its own projected bounding box; all parts of all people
    go through the same few array operations; the nearest hit per pixel wins (z-buffer), and
    only if it is nearer than the backdrop.
    """
    bg_rgb, bg_depth, bg_xy = backdrop
    h, w = bg_depth.shape
    P = len(b)
    rgb = bg_rgb.copy()
    ids = np.zeros((h, w), np.int32)
    zero = np.zeros(P, np.int64)
    none = np.full((P, 4), -1, np.int64)
    if P == 0:
        return ViewRender(rgb, ids, zero, zero.copy(), none, none.copy(), np.zeros(P, bool))
    hits = _cast_people(cam, primitives(b))
    pf, win = _zbuffer(hits, P, w, bg_depth)
    rows, cols, pidx = hits.rows, hits.cols, hits.pidx
    sp, s_rows, s_cols = pidx[pf], rows[pf], cols[pf]
    n_in = np.bincount(sp, minlength=P)
    n_vis = np.bincount(pidx[win], minlength=P)
    box_full = _boxes_of(sp, s_cols, s_rows, P)
    box_vis = _boxes_of(pidx[win], cols[win], rows[win], P)
    cut = np.zeros(P, bool)
    edge = (s_cols == 0) | (s_cols == w - 1) | (s_rows == 0) | (s_rows == h - 1)
    cut[np.unique(sp[edge])] = True
    if shadows:
        _contact_shadows(rgb, bg_xy, cam, b)
    X = cam.center + hits.t[win, None].astype(np.float64) * hits.d[win]
    col = shade_people(X, hits.k[win], hits.surf[win], pidx[win], hits.prim, b)
    flat = rows[win] * w + cols[win]
    rgb.reshape(-1, 3)[flat] = col
    ids.reshape(-1)[flat] = (b.ids[pidx[win]] + 1).astype(np.int32)
    return ViewRender(rgb, ids, n_in, n_vis, box_full, box_vis, cut)


SHADOW_RADIUS = 0.33  # metres: soft contact shadow around the feet


def _contact_shadows(rgb, bg_xy, cam: Camera, b: Bodies) -> None:
    """Darken the ground under each person (soft disc, slightly away from the sun)."""
    off = -SUN[:2] / max(np.linalg.norm(SUN[:2]), 1e-9) * 0.12
    centre = b.xy + off
    k = 8
    ang = 2 * np.pi * np.arange(k) / k
    r = 1.6 * SHADOW_RADIUS
    pts = np.zeros((len(b), k, 3))
    pts[..., 0] = centre[:, None, 0] + r * np.cos(ang)
    pts[..., 1] = centre[:, None, 1] + r * np.sin(ang)
    rows, cols, owner = _rect_pixels(_project_rects(cam, pts))
    if not len(owner):
        return
    h, w = bg_xy.shape[:2]
    flat = rows * w + cols
    xy = bg_xy.reshape(-1, 2)[flat]
    r2 = ((xy - centre[owner]) ** 2).sum(1) / SHADOW_RADIUS ** 2
    logf = np.log1p(-0.5 * np.exp(-2.2 * np.nan_to_num(r2, nan=1e9)))
    fac = np.exp(np.bincount(flat, weights=logf, minlength=h * w)).astype(np.float32)
    rgb *= fac.reshape(h, w, 1)


def finish_image(rgb: np.ndarray, rng: np.random.Generator, gain=(1.0, 1.0, 1.0), noise: int = 3,
                 blur: float = 0.55) -> np.ndarray:
    """Linear float image -> display uint8 RGB: camera gain, optics blur (3 x 3 Gaussian),
    sensor noise (uniform integers in [-noise, noise])."""
    img = np.clip(rgb * (np.asarray(gain, np.float32) * np.float32(255.0)), 0, 255)
    if blur > 0:
        import cv2
        img = cv2.GaussianBlur(img, (3, 3), blur)
    if noise > 0:
        img += rng.integers(-int(noise), int(noise) + 1, img.shape, dtype=np.int8)
    return np.clip(img + np.float32(0.5), 0, 255).astype(np.uint8)
