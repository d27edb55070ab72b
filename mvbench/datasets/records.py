"""The nouns of a dataset frame: Box, Person, OutsidePerson (pixels and metres)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    """An axis-aligned image box in pixels of the dataset's own images."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @property
    def bottom_centre(self) -> tuple[float, float]:
        return ((self.xmin + self.xmax) / 2.0, float(self.ymax))

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin

    def as_array(self) -> np.ndarray:
        return np.array([self.xmin, self.ymin, self.xmax, self.ymax], dtype=np.float64)


@dataclass(frozen=True)
class Person:
    """An annotated person: id, positionID on the dataset grid, ground xy (metres), a box per view."""

    id: int
    position_id: int
    xy: np.ndarray
    boxes: tuple  # one Box or None per view

    @property
    def visible(self) -> bool:
        return any(b is not None for b in self.boxes)


@dataclass(frozen=True)
class OutsidePerson:
    """A person outside the detection area ("+" datasets): world xy (metres), per-view box and
    standing point (foot pixel) or None, and the per-view world points as the file gives them."""

    id: int
    xy: np.ndarray
    boxes: tuple
    standing_points: tuple
    world_points: tuple
