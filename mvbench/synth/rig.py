"""Camera rigs of the synthetic scene: poses like Wildtrack's, MultiviewX's or a ring, with the
dataset layout each is written in (metres, degrees; intrinsics at 1920 x 1080 pixels)."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from mvbench.datasets.kinds import DatasetKind, get_kind
from mvbench.errors import UsageError
from mvbench.geometry import Camera, look_rotation, rodrigues, rotation_to_rvec
from mvbench.grid import MULTIVIEWX_GRID, WILDTRACK_GRID, GroundGrid
from mvbench.synth.backdrop import Environment

FRAME_DT = 0.5  # seconds between annotated frames (Wildtrack: every 5th frame at 10 fps; MultiviewX 2 fps)
RIGS = ("wildtrack", "multiviewx", "ring:N")


def annotation_stem(kind: str, frame: int) -> str:
    """File stem of a frame's annotation (and truth) file in a layout: Wildtrack 00000005, MultiviewX 00005."""
    return f"{frame:0{get_kind(kind).annotation_digits}d}"


def image_stem(kind: str, frame: int) -> str:
    """File stem of a frame's images (and truth masks) in a layout: Wildtrack 00000005, MultiviewX 0005."""
    return f"{frame:0{get_kind(kind).image_digits}d}"


@dataclass(frozen=True)
class CameraSpec:
    """A camera placed by pose: centre (m), yaw (direction of view in the ground plane, degrees
    from +X towards +Y), pitch (down from horizontal), roll; intrinsics at 1920 x 1080 pixels;
    ``dist`` the OpenCV distortion written to ``intrinsic_original`` (the rendered images are
    distortion-free, as Wildtrack's undistorted frames are)."""

    name: str
    centre: tuple[float, float, float]
    yaw: float
    pitch: float
    roll: float = 0.0
    f: float = 1740.0
    aspect: float = 1.0
    principal: tuple[float, float] = (960.0, 540.0)
    dist: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def camera(self, scale: float) -> Camera:
        """The calibrated camera for images of ``scale`` x (1920, 1080) pixels.

        R is rebuilt from its own rotation vector, so the camera equals the one read back from the
        written XML (rvec is what the files store) to rounding.
        """
        yaw, pitch, roll = np.radians([self.yaw, self.pitch, self.roll])
        fwd = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), -math.sin(pitch)])
        R = rodrigues(rotation_to_rvec(look_rotation(fwd, roll)))
        C = np.asarray(self.centre, dtype=np.float64)
        w, h = image_size_for(scale)
        sx, sy = w / 1920.0, h / 1080.0
        K = np.array([[self.f * sx, 0.0, self.principal[0] * sx],
                      [0.0, self.f * self.aspect * sy, self.principal[1] * sy], [0.0, 0.0, 1.0]])
        return Camera(K=K, R=R, t=-R @ C, dist=np.zeros(5), image_size=(w, h), name=self.name)

    def to_dict(self) -> dict:
        return {"name": self.name, "centre_m": list(self.centre), "yaw_deg": self.yaw, "pitch_deg": self.pitch,
                "roll_deg": self.roll, "f_px_1920": self.f, "aspect": self.aspect,
                "principal_px_1920": list(self.principal), "distortion_original": list(self.dist)}


def image_size_for(scale: float) -> tuple[int, int]:
    return max(8, int(round(1920 * scale))), max(8, int(round(1080 * scale)))



@dataclass(frozen=True)
class Rig:
    """A camera layout with the dataset layout it is written in (kind 'wildtrack' or 'multiviewx')."""

    name: str
    kind: str
    grid: GroundGrid
    specs: tuple[CameraSpec, ...]
    env: Environment
    #: where its people walk by default (``--density``): the rig's dataset's train density, or uniform
    density: str = "uniform"

    @property
    def layout(self) -> DatasetKind:
        """The registry entry of the dataset layout the rig is written in."""
        return get_kind(self.kind)

    @property
    def frame_step(self) -> int:
        return self.layout.frame_step

    @property
    def image_format(self) -> str:
        return self.layout.image_format

    @property
    def n_views(self) -> int:
        return len(self.specs)

    @property
    def max_frames(self) -> int:
        """The most frames whose numbers fit the layout's image file names."""
        return (10 ** self.layout.image_digits - 1) // self.frame_step + 1

    def cameras(self, scale: float) -> list[Camera]:
        return [s.camera(scale) for s in self.specs]

    def frame_numbers(self, n: int) -> list[int]:
        return [i * self.frame_step for i in range(n)]

    def annotation_stem(self, frame: int) -> str:
        return annotation_stem(self.kind, frame)

    def image_stem(self, frame: int) -> str:
        return image_stem(self.kind, frame)

    def to_dict(self) -> dict:
        return {"name": self.name, "layout": self.kind, "frame_step": self.frame_step,
                "frame_interval_s": FRAME_DT, "cameras": [s.to_dict() for s in self.specs],
                "environment": self.env.to_dict()}


def _walls(grid: GroundGrid, specs, margin: float = 7.0) -> tuple[float, float, float, float]:
    x0, x1, y0, y1 = grid.extent
    cx = [s.centre[0] for s in specs]
    cy = [s.centre[1] for s in specs]
    return (min(x0, *cx) - margin, max(x1, *cx) + margin, min(y0, *cy) - margin, max(y1, *cy) + margin)


def _wildtrack_specs() -> tuple[CameraSpec, ...]:
    # poses modelled on the released Wildtrack rig (two CVLab cameras share a pole), rounded
    d = lambda k1, k2, p1, p2, k3: (k1, k2, p1, p2, k3)  # noqa: E731
    return (
        CameraSpec("CVLab1", (9.0, -6.0, 2.9), 118.0, 13.5, 1.5, 1743, 0.995, (935, 444), d(-0.40, 0.55, 0.008, 0.002, -0.62)),
        CameraSpec("CVLab2", (-1.2, 24.0, 2.0), -57.0, 14.5, -1.0, 1707, 1.007, (978, 417), d(-0.35, 0.40, 0.001, -0.001, -0.40)),
        CameraSpec("CVLab3", (9.0, 17.7, 2.65), -115.0, 13.5, -2.5, 1739, 1.008, (907, 462), d(-0.38, 0.48, 0.004, 0.000, -0.55)),
        CameraSpec("CVLab4", (9.1, -5.9, 2.8), 149.0, 17.0, 1.0, 1725, 0.998, (995, 520), d(-0.36, 0.44, 0.002, 0.003, -0.50)),
        CameraSpec("IDIAP1", (-4.0, 9.4, 1.7), -12.0, 8.7, 0.5, 1709, 1.016, (936, 465), d(-0.30, 0.20, 0.001, 0.001, -0.10)),
        CameraSpec("IDIAP2", (-1.6, -10.6, 2.25), 63.0, 8.8, 0.6, 1743, 1.002, (1001, 362), d(-0.32, 0.25, 0.000, 0.002, -0.15)),
        CameraSpec("IDIAP3", (11.8, 1.9, 3.4), 156.0, 20.0, 2.7, 1732, 1.015, (931, 459), d(-0.31, 0.22, 0.002, 0.000, -0.12)),
    )


def _multiviewx_specs() -> tuple[CameraSpec, ...]:
    # MultiviewX's ideal 900 px cameras at 1.8-2.5 m on the edges of the square; wide angle, so
    # the feet of people close to a camera leave the image
    return (
        CameraSpec("Camera1", (6.7, 15.7, 2.3), -90.0, 10.0, 0.0, 900),
        CameraSpec("Camera2", (4.4, 0.8, 2.5), 53.0, 10.0, 2.0, 900),
        CameraSpec("Camera3", (17.0, 0.9, 2.0), 111.0, 9.0, 0.0, 900),
        CameraSpec("Camera4", (23.9, 19.5, 2.4), -127.0, 10.5, -0.3, 900),
        CameraSpec("Camera5", (23.9, 7.7, 1.8), 162.0, 8.0, -0.5, 900),
        CameraSpec("Camera6", (1.0, 7.8, 2.2), 10.0, 11.0, 0.8, 900),
    )


#: the ring rig's detection area: 20 m x 20 m from (0, 0), 2.5 cm cells, x-fastest positionIDs
RING_GRID = GroundGrid((0.0, 0.0), 0.025, (800, 800), "mvbench-ring")


def _ring_specs(n: int) -> tuple[CameraSpec, ...]:
    cx, cy = 10.0, 10.0
    specs = []
    for i in range(n):
        a = 2 * math.pi * i / n + math.pi / 4
        r = 15.0
        z = 3.5 + 0.6 * ((i % 3) - 1)
        yaw = math.degrees(math.atan2(cy - (cy + r * math.sin(a)), cx - (cx + r * math.cos(a))))
        specs.append(CameraSpec(f"Camera{i + 1}", (round(cx + r * math.cos(a), 4), round(cy + r * math.sin(a), 4), z),
                                round(yaw, 4), round(math.degrees(math.atan2(z, 11.0)), 4), 0.0, 1000))
    return tuple(specs)


def rig_from_specs(name: str, grid: GroundGrid, specs, walls_around=None, style: str = "slabs", salt: int = 0) -> Rig:
    """A rig of given cameras around ``grid``, written in the MultiviewX layout (as ``ring:N``):
    the courtyard's walls stand 7 m beyond the grid and every camera of ``walls_around`` (default
    ``specs``; several rigs of one ground area pass all their cameras to share one courtyard)."""
    specs = tuple(specs)
    return Rig(name, "multiviewx", grid, specs,
               Environment(grid.extent, _walls(grid, tuple(walls_around or specs)), style, salt))


def make_rig(name: str = "wildtrack", salt: int = 0) -> Rig:
    """'wildtrack' (7 cameras around and above 12 x 36 m, Wildtrack layout), 'multiviewx' (6 low,
    wide cameras around 25 x 16 m, MultiviewX layout) or 'ring:N' (N cameras on a 15 m ring
    around RING_GRID's 20 x 20 m, MultiviewX layout)."""
    key = str(name).strip().lower()
    if key == "wildtrack":
        specs = _wildtrack_specs()
        return Rig("wildtrack", "wildtrack", WILDTRACK_GRID, specs,
                   Environment(WILDTRACK_GRID.extent, _walls(WILDTRACK_GRID, specs), "slabs", salt), "wildtrack")
    if key == "multiviewx":
        specs = _multiviewx_specs()
        return Rig("multiviewx", "multiviewx", MULTIVIEWX_GRID, specs,
                   Environment(MULTIVIEWX_GRID.extent, _walls(MULTIVIEWX_GRID, specs), "cobbles", salt), "multiviewx")
    m = re.fullmatch(r"ring:(\d+)", key)
    if m:
        n = int(m.group(1))
        if not 1 <= n <= 64:
            raise UsageError(f"ring:{n}: the number of cameras must be 1..64")
        return rig_from_specs(f"ring:{n}", RING_GRID, _ring_specs(n), salt=salt)
    raise UsageError(f"unknown rig {name!r}", hint=f"use {', '.join(RIGS)} (e.g. ring:8)")
