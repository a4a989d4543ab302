"""Friction maps: where on a terrain the wheels feel which friction, and the layouts presets draw them from.

A map is a grid of (rows, cols) cells over the terrain's extent (`TerrainSpec.friction_map`): cell (i, j)
covers x in [-size_x/2 + j size_x/cols, -size_x/2 + (j+1) size_x/cols) and y likewise with i and rows;
points off the map take the nearest edge cell. The layouts here are bands across the route (one row,
MAP_CELL columns), drawn from a seeded generator:

    Split(first=0.9, second=0.4, boundary=(-3.5, -2.5))   # 0.9 before a line across the route, 0.4 beyond
    Stripes(values=(0.9, 0.4), width=(1.0, 2.0))          # bands of 1-2 m alternating between 0.9 and 0.4

offroad_sim applies the map (the wheels' friction follows the cell under each wheel) and draws it (the
frames and the Rerun recording tint low friction blue, `friction_tint`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from terrains.spec import MAX_FRICTION, MIN_FRICTION, TerrainSpec

MAP_CELL = 0.1
"""Cell width of the layouts' maps along x, metres: half a control step's travel at top speed (0.2 m)."""
TINT_RGB = (40, 90, 230)
"""The colour low friction is tinted towards (RGB)."""
TINT_FULL, TINT_NONE = 0.4, 0.9
"""Friction at and below which the tint is full (grass), and at and above which there is none (concrete)."""
TINT_STRENGTH = 0.65
"""Share of TINT_RGB in the colour of fully tinted ground."""


class FrictionLayout(Protocol):
    """Draws friction maps for a terrain extent; `values` are the frictions its maps hold."""

    @property
    def values(self) -> tuple[float, ...]: ...

    def draw(self, rng: np.random.Generator, spec: TerrainSpec) -> np.ndarray: ...


def _check_values(values: tuple[float, ...]) -> None:
    for value in values:
        if not (math.isfinite(value) and MIN_FRICTION <= value <= MAX_FRICTION):
            raise ValueError(f"layout friction must lie in [{MIN_FRICTION:g}, {MAX_FRICTION:g}], got {value!r}")


def _check_range(name: str, bounds: tuple[float, float]) -> None:
    low, high = bounds
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ValueError(f"{name} must be a finite range (low <= high), got {bounds!r}")


def cell_centres(spec: TerrainSpec) -> np.ndarray:
    """x, metres, of the centre of each column of a layout's map of `spec`: as many equal columns as make
    them at most MAP_CELL wide, or as the heightmap has samples along x where that is fewer."""
    cols = min(math.ceil(spec.size_x / MAP_CELL - 1e-9), spec.shape[1])
    return -spec.size_x / 2 + (np.arange(cols) + 0.5) * (spec.size_x / cols)


@dataclass(frozen=True)
class Split:
    """Two surfaces divided by a line across the route (x = boundary, metres): `first` where x < boundary,
    `second` beyond; the boundary is drawn uniform in `boundary` (one draw per map)."""

    first: float
    second: float
    boundary: tuple[float, float]

    def __post_init__(self) -> None:
        _check_values(self.values)
        _check_range("boundary", self.boundary)

    @property
    def values(self) -> tuple[float, ...]:
        return (self.first, self.second)

    def draw(self, rng: np.random.Generator, spec: TerrainSpec) -> np.ndarray:
        """A (1, cols) map for the extent of `spec` (`cell_centres`)."""
        line = float(rng.uniform(*self.boundary))
        return np.where(cell_centres(spec) < line, self.first, self.second)[None, :]


@dataclass(frozen=True)
class Stripes:
    """Bands across the route alternating between two frictions; each band's width is uniform in `width`
    (metres), the value of the first band (at -size_x/2) is a fair coin and the first band keeps a uniform
    fraction of its width (the phase)."""

    pair: tuple[float, float]
    width: tuple[float, float]

    def __post_init__(self) -> None:
        _check_values(self.values)
        _check_range("width", self.width)
        if not self.width[0] > 0:
            raise ValueError(f"stripe widths must be positive, got {self.width!r}")

    @property
    def values(self) -> tuple[float, ...]:
        return self.pair

    def draw(self, rng: np.random.Generator, spec: TerrainSpec) -> np.ndarray:
        """A (1, cols) map for the extent of `spec` (`cell_centres`)."""
        which = int(rng.integers(2))
        edge = -spec.size_x / 2 + float(rng.uniform(0.0, 1.0)) * float(rng.uniform(*self.width))
        edges, owners = [edge], [which]
        while edge < spec.size_x / 2:
            which = 1 - which
            edge += float(rng.uniform(*self.width))
            edges.append(edge)
            owners.append(which)
        band = np.searchsorted(np.array(edges), cell_centres(spec), side="right")
        return np.array(self.pair)[np.array(owners)[band]][None, :]


def cell_index(grid_shape: tuple[int, int], size_x: float, size_y: float, x: np.ndarray,
               y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(row, column) of the map cell under world points (x, y), metres; off the map: the nearest edge cell."""
    rows, cols = grid_shape
    col = np.clip(np.floor((np.asarray(x, dtype=np.float64) + size_x / 2) * (cols / size_x)), 0, cols - 1)
    row = np.clip(np.floor((np.asarray(y, dtype=np.float64) + size_y / 2) * (rows / size_y)), 0, rows - 1)
    return row.astype(np.int64), col.astype(np.int64)


def friction_at(grid: np.ndarray, size_x: float, size_y: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The friction of map `grid` (rows, cols) at world points (x, y), metres (`cell_index`)."""
    row, col = cell_index(grid.shape, size_x, size_y, x, y)
    return grid[row, col]


def friction_tint(rgb: np.ndarray, friction: np.ndarray) -> np.ndarray:
    """Colours `rgb` (..., 3, 0-255) blended towards TINT_RGB by friction: by TINT_STRENGTH at TINT_FULL
    and below, not at all at TINT_NONE and above, linearly between; float64."""
    share = np.clip((TINT_NONE - np.asarray(friction, dtype=np.float64)) / (TINT_NONE - TINT_FULL), 0.0, 1.0)
    share = (TINT_STRENGTH * share)[..., None]
    return (1.0 - share) * np.asarray(rgb, dtype=np.float64) + share * np.array(TINT_RGB, dtype=np.float64)
