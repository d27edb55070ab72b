"""Where synthetic people walk: ground-plane densities (``--density``) made from a dataset's train
annotations, their files, and how the walk model reads them (metres, probability per cell).

A density is a probability map on a coarse grid of the dataset's world (``Density.grid``): the
train positions counted per cell, smoothed by a Gaussian of ``sigma`` metres, mixed with a
``floor`` fraction of uniform mass over the map, normalised to sum 1. It is written as
``<name>.density.json`` (grid, parameters, the command that made it, input hashes) beside the
float64 array ``<name>.density.npy`` (index ``[gx, gy]``), like the masks (annotations/README.md).
``tools/make/make_density.py`` makes them; ``annotations/wildtrack.density.json`` and
``annotations/multiviewx.density.json`` ship with mvbench.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from mvbench.errors import DataError, UsageError
from mvbench.grid import GroundGrid

#: the named densities synth knows (``FILE`` is any other .density.json)
NAMED = ("uniform", "wildtrack", "multiviewx")
FORMAT = "mvbench-density-1"
#: the walk model's pull towards denser cells: acceleration (m/s^2) per unit of d(log p)/dx
#: (1/m), capped at PULL_MAX
PULL_GAIN = 0.5
PULL_MAX = 1.5


def occupancy_density(xy, grid: GroundGrid, sigma: float = 0.4, floor: float = 0.01) -> np.ndarray:
    """(nx, ny) probability map of positions ``xy`` (N, 2) metres on ``grid``: counts per cell,
    Gaussian-smoothed by ``sigma`` m, mixed with ``floor`` of uniform mass, summing to 1."""
    from scipy import ndimage
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    c = np.floor((xy - np.asarray(grid.origin)) / grid.cell).astype(np.int64)
    ok = (c[:, 0] >= 0) & (c[:, 0] < grid.nx) & (c[:, 1] >= 0) & (c[:, 1] < grid.ny)
    if not ok.any():
        raise UsageError("no position falls on the density's grid")
    if not (sigma >= 0 and 0 <= floor < 1):
        raise UsageError(f"--sigma must be >= 0 and --floor in [0, 1), got {sigma}, {floor}")
    occ = np.zeros((grid.nx, grid.ny), dtype=np.float64)
    np.add.at(occ, (c[ok, 0], c[ok, 1]), 1.0)
    smooth = ndimage.gaussian_filter(occ, sigma / grid.cell, mode="constant") if sigma > 0 else occ
    p = (1 - floor) * smooth / smooth.sum() + floor / smooth.size
    return p / p.sum()


class Density:
    """A probability map ``prob`` (nx, ny) on ``grid``: draws start points and steers walkers.
    ``uses_test_labels``: made from a test split (its file says ``use_test_labels: true``; never a
    shipped density): synth warns and records it in the set's marker."""

    uses_test_labels = False

    def __init__(self, name: str, grid: GroundGrid, prob: np.ndarray, uses_test_labels: bool = False):
        prob = np.asarray(prob, dtype=np.float64)
        if prob.shape != (grid.nx, grid.ny) or not np.all(np.isfinite(prob)) or (prob < 0).any() or prob.sum() <= 0:
            raise DataError(f"density {name}: the array must be ({grid.nx}, {grid.ny}), finite, >= 0, not all 0")
        self.name, self.grid, self.prob = name, grid, prob / prob.sum()
        self.uses_test_labels = bool(uses_test_labels)
        logp = np.log(self.prob + 1e-12)
        gx, gy = np.gradient(logp, grid.cell)
        self._grad = np.stack([gx, gy], -1)

    def within(self, bbox) -> "Density":
        """The same map with the cells whose centre lies outside ``bbox`` (x0, x1, y0, y1) emptied."""
        x0, x1, y0, y1 = bbox
        cx = self.grid.origin[0] + self.grid.cell * (np.arange(self.grid.nx) + 0.5)
        cy = self.grid.origin[1] + self.grid.cell * (np.arange(self.grid.ny) + 0.5)
        keep = ((x0 <= cx) & (cx <= x1))[:, None] & ((y0 <= cy) & (cy <= y1))[None, :]
        if not (self.prob * keep).sum() > 0:
            raise UsageError(f"--density {self.name}: the map has no mass inside the rig's area {tuple(bbox)}",
                             hint="use the rig's own density or --density uniform")
        out = Density.__new__(Density)
        out.name, out.grid, out._grad, out.uses_test_labels = self.name, self.grid, self._grad, self.uses_test_labels
        out.prob = self.prob * keep / (self.prob * keep).sum()
        return out

    def sample(self, rng, bbox) -> tuple[float, float]:
        """One point (metres) drawn from the map: a cell by its probability, then uniformly in
        it, clipped to ``bbox`` (x0, x1, y0, y1)."""
        if not hasattr(self, "_cdf"):
            self._cdf = np.cumsum(self.prob.ravel())
        k = min(int(np.searchsorted(self._cdf, rng.random() * self._cdf[-1], side="right")), self.prob.size - 1)
        gx, gy = divmod(k, self.grid.ny)
        u = rng.random(2)
        x = self.grid.origin[0] + self.grid.cell * (gx + u[0])
        y = self.grid.origin[1] + self.grid.cell * (gy + u[1])
        return float(np.clip(x, bbox[0], bbox[1])), float(np.clip(y, bbox[2], bbox[3]))

    def pull(self, xy) -> np.ndarray:
        """(N, 2) acceleration (m/s^2) towards denser cells at points ``xy`` (N, 2): PULL_GAIN x the
        gradient of log p, capped at PULL_MAX; 0 off the map."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        c = np.floor((xy - np.asarray(self.grid.origin)) / self.grid.cell).astype(np.int64)
        on = (c[:, 0] >= 0) & (c[:, 0] < self.grid.nx) & (c[:, 1] >= 0) & (c[:, 1] < self.grid.ny)
        g = np.zeros((len(xy), 2))
        g[on] = self._grad[c[on, 0], c[on, 1]] * PULL_GAIN
        n = np.linalg.norm(g, axis=1)
        return g * (np.minimum(n, PULL_MAX) / np.maximum(n, 1e-12))[:, None]


# ---- files -----------------------------------------------------------------------------------
def shipped_path(name: str) -> Path:
    """``annotations/<name>.density.json`` beside the shipped masks (a checkout's annotations/ or a
    wheel's mvbench/_annotations/)."""
    from mvbench.masks.maskfile import default_mask_path
    return default_mask_path(name).parent / f"{name}.density.json"


def save_density(path_json, density: Density, meta: dict, force: bool = False) -> Path:
    """Write ``<name>.density.json`` and ``<name>.density.npy`` beside it (the JSON last)."""
    from mvbench.fileio import write_json_and_array
    p = Path(path_json)
    if not p.name.endswith(".density.json"):
        raise UsageError("a density file's name must end in .density.json", p)
    npy = p.with_name(p.name[: -len(".json")] + ".npy")
    doc = {"format": FORMAT, "name": density.name, "grid": density.grid.to_dict(), "array": npy.name,
           "index": "prob[gx, gy]; cell (gx, gy) covers origin + cell * [gx, gx + 1) x [gy, gy + 1)", **meta}
    return write_json_and_array(p, npy, density.prob, doc, force)


def load_density(path) -> Density:
    """Read a ``.density.json`` and its array (DataError naming the file on anything wrong)."""
    from mvbench.fileio import read_bytes, read_text
    p = Path(path)
    try:
        doc = json.loads(read_text(p, "density file"))
        if doc.get("format") != FORMAT:
            raise DataError(f"not a density file (format {doc.get('format')!r}, expected {FORMAT!r})", p)
        grid = GroundGrid.from_dict(doc["grid"])
        arr_path = p.parent / str(doc["array"])
        if Path(doc["array"]).name != doc["array"]:
            raise DataError("'array' must name a file beside the JSON", p)
    except (ValueError, KeyError, TypeError, AttributeError) as e:
        raise DataError(f"not a readable density file: {e}", p) from None
    import io
    try:
        prob = np.load(io.BytesIO(read_bytes(arr_path, "density array")), allow_pickle=False)
    except ValueError as e:
        raise DataError(f"not a .npy array: {e}", arr_path) from None
    return Density(str(doc.get("name", p.stem)), grid, prob, uses_test_labels=doc.get("use_test_labels") is True)


def resolve_density(spec, rig) -> Density | None:
    """``--density`` value -> Density, or None for 'uniform' (the walk model of mvbench <= 0.x:
    byte-identical sets). None picks the rig's own (``Rig.density``)."""
    if spec is None:
        spec = rig.density
    if not isinstance(spec, (str, Path)):
        raise UsageError(f"--density must be uniform, wildtrack, multiviewx or a .density.json file, got {spec!r}")
    key = str(spec).strip()
    if key.lower() == "uniform":
        return None
    path = shipped_path(key.lower()) if key.lower() in NAMED else Path(key)
    if key.lower() not in NAMED and not path.name.endswith(".density.json"):
        raise UsageError(f"unknown density {spec!r}", hint="use uniform, wildtrack, multiviewx or a .density.json file")
    return load_density(path)
