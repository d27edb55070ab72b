"""The people of the synthetic scene as numbers: body primitives, clothing, and the shading of
their surface points (metres, radians; linear RGB in [0, 1]).

People are stacks of upright primitives (elliptic cylinders for legs, hips, torso, arms and neck;
ellipsoids for the head and the shoulders) with a gait; :mod:`mvbench.synth.render` casts them.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mvbench.synth.backdrop import SUN
from mvbench.synth.noise import hash01

#: body parts, in primitive order: 0 left leg, 1 right leg, 2 hips, 3 torso, 4 left arm,
#: 5 right arm, 6 neck, 7 head (ellipsoid), 8 shoulders (ellipsoid)
PARTS = ("leg_l", "leg_r", "hips", "torso", "arm_l", "arm_r", "neck", "head", "shoulders")
N_PRIM = len(PARTS)
#: parts that are ellipsoids (the others are capped upright elliptic cylinders)
ELLIPSOIDS = (7, 8)


@dataclass
class Bodies:
    """People of one frame as arrays over P people (metres, radians).

    xy (P,2) standing point; heading (P,) walking direction; phase (P,) gait phase; stride (P,)
    leg swing amplitude (0 for standing people); height (P,) top of head; width (P,) shoulder
    width; depth (P,) chest depth; ids (P,) person ids; look: Appearance rows for these people.
    """

    xy: np.ndarray
    heading: np.ndarray
    phase: np.ndarray
    stride: np.ndarray
    height: np.ndarray
    width: np.ndarray
    depth: np.ndarray
    ids: np.ndarray
    look: "Appearance"

    def __len__(self) -> int:
        return len(self.ids)


@dataclass
class Appearance:
    """Per-person clothing and skin (linear RGB rows in [0, 1]) and texture parameters."""

    shirt: np.ndarray      # (P, 3)
    shirt2: np.ndarray     # (P, 3) second colour of the pattern
    pattern: np.ndarray    # (P,) 0 plain, 1 horizontal stripes, 2 vertical stripes, 3 checks, 4 open jacket
    period: np.ndarray     # (P,) stripe period in metres
    trousers: np.ndarray   # (P, 3)
    shoes: np.ndarray      # (P, 3)
    skin: np.ndarray       # (P, 3)
    hair: np.ndarray       # (P, 3)
    sleeves: np.ndarray    # (P,) 1 long, 0 short
    salt: np.ndarray       # (P,) int, fabric grain

    def to_records(self) -> list[dict]:
        names = ["plain", "horizontal stripes", "vertical stripes", "checks", "open jacket"]
        out = []
        for i in range(len(self.pattern)):
            out.append({"shirt_rgb": [round(float(c), 4) for c in self.shirt[i]],
                        "shirt2_rgb": [round(float(c), 4) for c in self.shirt2[i]],
                        "pattern": names[int(self.pattern[i])], "period_m": round(float(self.period[i]), 4),
                        "trousers_rgb": [round(float(c), 4) for c in self.trousers[i]],
                        "skin_rgb": [round(float(c), 4) for c in self.skin[i]],
                        "hair_rgb": [round(float(c), 4) for c in self.hair[i]],
                        "long_sleeves": bool(self.sleeves[i])})
        return out


def random_appearance(rng: np.random.Generator, n: int) -> Appearance:
    """Distinct clothing for ``n`` people (hues spread by a golden-ratio walk, then jittered)."""
    def hsv(h, s, v):
        h = (h % 1.0) * 6
        i = np.floor(h).astype(int) % 6
        f = h - np.floor(h)
        p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
        table = np.stack([np.stack([v, t, p], -1), np.stack([q, v, p], -1), np.stack([p, v, t], -1),
                          np.stack([p, q, v], -1), np.stack([t, p, v], -1), np.stack([v, p, q], -1)], 0)
        return table[i, np.arange(len(h))]
    hue0 = rng.random()
    hues = (hue0 + 0.618034 * np.arange(n) + 0.08 * rng.standard_normal(n)) % 1.0
    shirt = hsv(hues, rng.uniform(0.35, 0.9, n), rng.uniform(0.35, 0.95, n))
    grey = rng.random(n) < 0.2  # some white / grey / black tops
    shirt[grey] = rng.uniform(0.08, 0.9, (int(grey.sum()), 1)) * np.ones(3)
    shirt2 = np.clip(1.0 - shirt * rng.uniform(0.4, 1.0, (n, 1)), 0.05, 0.95)
    trousers_pal = np.array([[0.12, 0.17, 0.32], [0.08, 0.08, 0.09], [0.35, 0.35, 0.37],
                             [0.55, 0.47, 0.33], [0.22, 0.3, 0.45], [0.3, 0.22, 0.18], [0.7, 0.7, 0.68]])
    trousers = trousers_pal[rng.integers(0, len(trousers_pal), n)] * rng.uniform(0.8, 1.2, (n, 1))
    shoes = rng.uniform(0.03, 0.4, (n, 1)) * np.array([1.0, 0.95, 0.9])
    tone = rng.uniform(0, 1, n)[:, None]
    skin = (1 - tone) * np.array([0.93, 0.74, 0.62]) + tone * np.array([0.36, 0.24, 0.17])
    hair_pal = np.array([[0.05, 0.04, 0.03], [0.25, 0.15, 0.08], [0.55, 0.42, 0.25], [0.7, 0.7, 0.68], [0.45, 0.2, 0.1]])
    hair = hair_pal[rng.integers(0, len(hair_pal), n)]
    return Appearance(shirt=np.clip(shirt, 0, 1), shirt2=shirt2, pattern=rng.integers(0, 5, n),
                      period=rng.uniform(0.05, 0.14, n), trousers=np.clip(trousers, 0, 1),
                      shoes=shoes, skin=skin, hair=hair, sleeves=(rng.random(n) < 0.7).astype(np.int64),
                      salt=rng.integers(0, 1 << 30, n))


def primitives(b: Bodies) -> dict:
    """Primitive parameters, each (P, N_PRIM): centre cx, cy, z0, z1 (cylinders: bottom and top;
    ellipsoids (torso, head): centre height in z0, vertical semi-axis in z1), lateral semi-axis
    al, frontal semi-axis af; ef, el (P, 2) the frontal and lateral unit directions."""
    P = len(b)
    H, W, D = b.height[:, None], b.width[:, None], b.depth[:, None]
    sw = b.stride * np.sin(b.phase)
    ch, sh = np.cos(b.heading), np.sin(b.heading)
    ef = np.stack([ch, sh], -1)  # frontal (walking) direction
    el = np.stack([-sh, ch], -1)  # lateral (left) direction
    lat = np.zeros((P, N_PRIM))
    fwd = np.zeros((P, N_PRIM))
    leg_off = 0.15 * W[:, 0]
    lat[:, 0], lat[:, 1] = leg_off, -leg_off
    fwd[:, 0], fwd[:, 1] = sw, -sw
    arm_off = 0.5 * W[:, 0] - 0.05
    lat[:, 4], lat[:, 5] = arm_off, -arm_off
    fwd[:, 4], fwd[:, 5] = -0.55 * sw, 0.55 * sw
    cx = b.xy[:, 0:1] + lat * el[:, 0:1] + fwd * ef[:, 0:1]
    cy = b.xy[:, 1:2] + lat * el[:, 1:2] + fwd * ef[:, 1:2]
    # legs to the crotch (0.49 H), hips, torso up to 0.77 H under rounded shoulders (an ellipsoid
    # up to 0.82 H), arms hanging from the shoulders, neck, an ellipsoid head whose top is H
    z0 = np.concatenate([np.zeros((P, 2)), 0.42 * H, 0.50 * H, 0.44 * H, 0.44 * H, 0.79 * H, H - 0.115,
                         0.765 * H], 1)
    z1 = np.concatenate([0.49 * H, 0.49 * H, 0.55 * H, 0.77 * H, 0.79 * H, 0.79 * H, 0.88 * H,
                         np.full((P, 1), 0.115), 0.055 * H], 1)
    leg_a = 0.155 * W
    al = np.concatenate([leg_a, leg_a, 0.35 * W, 0.5 * W - 0.075, np.full((P, 2), 0.045),
                         np.full((P, 1), 0.055), np.full((P, 1), 0.08), 0.5 * W - 0.02], 1)
    af = np.concatenate([0.2 * D + 0.015, 0.2 * D + 0.015, 0.42 * D, 0.5 * D, np.full((P, 2), 0.05),
                         np.full((P, 1), 0.055), np.full((P, 1), 0.097), 0.5 * D], 1)
    return {"cx": cx, "cy": cy, "z0": z0, "z1": z1, "al": al, "af": af, "ef": ef, "el": el}



def shade_people(X, k, surf, pidx, prim, b: Bodies) -> np.ndarray:
    """Colour (N, 3) of surface points X (N, 3) of part k of person pidx: part colour x texture
    x diffuse shading."""
    look = b.look
    n_pts = len(X)
    cx, cy = prim["cx"][pidx, k], prim["cy"][pidx, k]
    ef, el = prim["ef"][pidx], prim["el"][pidx]
    al, af = prim["al"][pidx, k], prim["af"][pidx, k]
    z0, z1 = prim["z0"][pidx, k], prim["z1"][pidx, k]
    rx, ry = X[:, 0] - cx, X[:, 1] - cy
    lcoord = rx * el[:, 0] + ry * el[:, 1]
    fcoord = rx * ef[:, 0] + ry * ef[:, 1]
    z = X[:, 2]
    H = b.height[pidx]
    head = k == 7
    ell = head | (k == 8)
    # normals: side of an elliptic cylinder, caps, or the head ellipsoid
    nl = np.where(surf > 0, 0.0, lcoord / (al * al))
    nf = np.where(surf > 0, 0.0, fcoord / (af * af))
    nz = np.where(surf == 1, 1.0, np.where(surf == 2, -1.0, 0.0))
    nz = np.where(ell, (z - z0) / (z1 * z1), nz)
    n = np.empty((n_pts, 3))
    n[:, 0] = nl * el[:, 0] + nf * ef[:, 0]
    n[:, 1] = nl * el[:, 1] + nf * ef[:, 1]
    n[:, 2] = nz
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    diffuse = np.clip(n @ SUN, 0, None)
    shade = 0.50 + 0.55 * diffuse + 0.08 * n[:, 2]
    # base colours by part
    col = np.empty((n_pts, 3))
    legs = k <= 2
    col[legs] = look.trousers[pidx[legs]]
    shoes = legs & (z < 0.065)
    col[shoes] = look.shoes[pidx[shoes]]
    body = ((k >= 3) & (k <= 5)) | (k == 8)
    phi = np.arctan2(fcoord / af, lcoord / al)  # angle around the part's axis, 0 = left side
    pat = look.pattern[pidx]
    per = look.period[pidx]
    stripe_h = (np.floor(z / per) % 2) == 1
    stripe_v = (np.floor((phi + np.pi) / (2 * np.pi) * 14) % 2) == 1
    use2 = np.where(pat == 1, stripe_h, np.where(pat == 2, stripe_v, np.where(pat == 3, stripe_h ^ stripe_v, False)))
    jacket = (pat == 4) & ((k == 3) | (k == 8)) & (fcoord > 0) & (np.abs(lcoord) < 0.35 * al)
    use2 = use2 | jacket
    shirt = np.where(use2[:, None], look.shirt2[pidx], look.shirt[pidx])
    col[body] = shirt[body]
    arms = (k == 4) | (k == 5)
    bare = arms & ((z < 0.49 * H) | ((look.sleeves[pidx] == 0) & (z < 0.68 * H)))
    col[bare] = look.skin[pidx[bare]]
    skin = (k == 6) | head
    col[skin] = look.skin[pidx[skin]]
    # hair: the top and the back of the head
    hair = head & ((z - z0 > 0.03) | ((fcoord < -0.01) & (z - z0 > -0.06)))
    col[hair] = look.hair[pidx[hair]]
    # fabric grain and a little ambient occlusion towards the feet
    grain = hash01(look.salt[pidx], np.floor(z / 0.025), np.floor((phi + np.pi) * 6), k)
    col *= (0.92 + 0.16 * grain)[:, None]
    ao = 0.75 + 0.25 * np.clip(z / 0.4, 0, 1)
    return np.clip(col * (shade * ao)[:, None], 0, 1.2)


