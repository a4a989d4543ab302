"""Robot-centric, heading-aligned elevation footprint: the patch of terrain under and ahead of the car.

The patch is an image of the terrain seen from above with the car's forward direction pointing up:
`patch[r, c]` is the elevation (metres) relative to the terrain under the car, at forward offset
`FOOTPRINT.forward[r]` (row 0 farthest ahead) and lateral offset `FOOTPRINT.lateral[c]` (column 0 on the
car's left). Elevations are bilinear samples of the heightmap; points off the map take the nearest edge.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class FootprintLayout:
    """Where the footprint's samples lie in the car's frame.

    Attributes:
        rows: samples along the car's forward axis.
        cols: samples along the car's lateral axis.
        spacing: distance between neighbouring samples, metres.
        behind: how far the patch reaches behind the car's centre, metres.
    """

    rows: int = 32
    cols: int = 32
    spacing: float = 0.1
    behind: float = 0.8

    @property
    def forward(self) -> np.ndarray:
        """Forward offset of each row, metres (descending: row 0 is farthest ahead)."""
        return -self.behind + self.spacing * np.arange(self.rows)[::-1]

    @property
    def lateral(self) -> np.ndarray:
        """Lateral offset of each column, metres (descending: column 0 is farthest left)."""
        return self.spacing * ((self.cols - 1) / 2 - np.arange(self.cols))


FOOTPRINT = FootprintLayout()
"""The footprint every observation uses: 32 x 32 samples at 0.1 m, 0.8 m behind to 2.3 m ahead of the
car's centre and 1.55 m to each side (a 0.48 m car at up to 2 m/s sees about a second ahead)."""


@functools.cache
def sample_offsets(layout: FootprintLayout) -> tuple[np.ndarray, np.ndarray]:
    """(forward, lateral) offsets, metres, each (rows * cols + 1,): the samples in row-major order, then
    the car's own position (0, 0) whose elevation is the reference."""
    forward, lateral = np.meshgrid(layout.forward, layout.lateral, indexing="ij")
    return np.append(forward.ravel(), 0.0), np.append(lateral.ravel(), 0.0)


@numba.njit(inline="always")
def _grid_cell(nx: int, u_max: float, v_max: float, u: float, v: float) -> tuple[float, float, float]:
    """The cell under grid coordinates u (column), v (row), clamped to [0, u_max] x [0, v_max]: the row-major
    index of its lower corner on a grid of `nx` columns (an integral float), then the fractions of u and v
    inside it."""
    u = min(max(u, 0.0), u_max)
    v = min(max(v, 0.0), v_max)
    col, row = np.floor(u), np.floor(v)
    return row * nx + col, u - col, v - row


@numba.njit(inline="always")
def _interpolate(flat: np.ndarray, nx: np.uint64, index: np.uint64, u: float, v: float) -> float:
    """Bilinear interpolation of the float32 grid `flat` (row-major, `nx` columns) in the cell whose lower
    corner is `index`, at fractions u, v; float64 arithmetic on float32 corner values."""
    one = np.uint64(1)
    h00, h01 = flat[index], flat[index + one]
    h10, h11 = flat[index + nx], flat[index + nx + one]
    top = np.float64(h01 - h00) * u + np.float64(h00)  # the corner differences in float32, as numpy did
    bottom = (np.float64(h11 - h10) * u + np.float64(h10)) * v
    return top * (1.0 - v) + bottom


@numba.njit(nogil=True, cache=True)
def _heights_at(flat: np.ndarray, grid: np.ndarray, x: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:
    """out[i] = elevation at world point (x[i], y[i]); `flat`, `grid` as in `HeightmapSampler`."""
    nx, ny, half_x, half_y, cell = int(grid[0]), int(grid[1]), grid[2], grid[3], grid[4]
    for i in range(x.shape[0]):
        index, u, v = _grid_cell(nx, nx - 1.0001, ny - 1.0001, (x[i] + half_x) / cell, (y[i] + half_y) / cell)
        out[i] = _interpolate(flat, np.uint64(nx), np.uint64(index), u, v)


@numba.njit(nogil=True, cache=True)
def footprint_of(flat: np.ndarray, grid: np.ndarray, x: float, y: float, cos: float, sin: float, fwd: np.ndarray,
                 lat: np.ndarray, out: np.ndarray) -> None:  # fmt: skip
    """out[i] = elevation at offset (fwd[i], lat[i]) metres of the pose (x, y, heading) minus the elevation
    at the pose itself (the last offset, (0, 0)); `flat`, `grid` as in `HeightmapSampler`, `fwd`, `lat` from
    `sample_offsets`, out float32 (rows * cols,). Each point is computed as `_heights_at` computes it."""
    nx, ny, half_x, half_y, cell = int(grid[0]), int(grid[1]), grid[2], grid[3], grid[4]
    m = fwd.shape[0]
    index, u, v = np.empty(m, dtype=np.uint64), np.empty(m), np.empty(m)
    # Every point's cell first, then the interpolations: the first loop compiles to SIMD instructions, which
    # the gathers of the interpolation would prevent if both were one loop (3x faster here, the same bits).
    for i in range(m):  # world point = pose + R(heading) (forward, lateral), then grid coordinates
        corner, u[i], v[i] = _grid_cell(nx, nx - 1.0001, ny - 1.0001, (cos * fwd[i] + x - sin * lat[i] + half_x) / cell,
                                        (sin * fwd[i] + y + cos * lat[i] + half_y) / cell)  # fmt: skip
        index[i] = np.uint64(corner)
    elevation = u  # overwritten in place: u[i] is read once, just before elevation[i] is written
    for i in range(m):
        elevation[i] = _interpolate(flat, np.uint64(nx), index[i], u[i], v[i])
    reference = elevation[m - 1]
    for i in range(m - 1):
        out[i] = np.float32(elevation[i] - reference)


@numba.njit(nogil=True, cache=True)
def _footprints(
    flat: np.ndarray, grid: np.ndarray, poses: np.ndarray, fwd: np.ndarray, lat: np.ndarray, out: np.ndarray
) -> None:
    """out[k] = `footprint_of` pose k; poses[k] = (x, y, cos heading, sin heading)."""
    for k in range(poses.shape[0]):
        footprint_of(flat, grid, poses[k, 0], poses[k, 1], poses[k, 2], poses[k, 3], fwd, lat, out[k])


class HeightmapSampler:
    """Bilinear elevation lookup on a heightmap whose centre is the world origin (compiled with numba:
    one call samples every point).

    Args:
        heights: (ny, nx) elevations in metres; row i is at y = -size_y/2 + i*cell, column j at
            x = -size_x/2 + j*cell (MuJoCo's heightfield convention).
        cell_size: grid spacing, metres.
    """

    def __init__(self, heights: np.ndarray, cell_size: float) -> None:
        self.heights = np.ascontiguousarray(heights, dtype=np.float32)
        self.cell_size = float(cell_size)
        ny, nx = self.heights.shape
        self.half_extent = np.array([(nx - 1) * cell_size / 2, (ny - 1) * cell_size / 2])
        self.flat = self.heights.ravel()
        self.grid = np.array([nx, ny, *self.half_extent, self.cell_size])
        """(nx, ny, half_x, half_y, cell) as float64: with `flat` (the float32 heights, row-major), what the
        compiled samplers read of the map."""

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevation (metres) at world points (x, y), any matching shapes; clamped at the map's edge."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        out = np.empty(x.shape)
        _heights_at(self.flat, self.grid, x.ravel(), y.ravel(), out.reshape(-1))
        return out[()]

    def footprints(
        self, x: np.ndarray, y: np.ndarray, heading: np.ndarray, layout: FootprintLayout = FOOTPRINT
    ) -> np.ndarray:
        """Footprint patches for N poses: (N, rows, cols) float32 elevations relative to the ground at
        each pose. `x`, `y` in metres, `heading` in radians (yaw about world z), all shape (N,)."""
        x, y, heading = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (x, y, heading))
        poses = np.stack([x, y, np.cos(heading), np.sin(heading)], axis=1)
        out = np.empty((len(poses), layout.rows, layout.cols), dtype=np.float32)
        self.footprints_into(poses, out.reshape(len(poses), -1), layout)
        return out

    def footprints_into(self, poses: np.ndarray, out: np.ndarray, layout: FootprintLayout = FOOTPRINT) -> None:
        """`footprints` without allocations: poses (N, 4) float64 rows (x, y, cos heading, sin heading),
        out (N, rows * cols) float32, row-major patches."""
        fwd, lat = sample_offsets(layout)
        _footprints(self.flat, self.grid, poses, fwd, lat, out)

    def footprint(self, x: float, y: float, heading: float, layout: FootprintLayout = FOOTPRINT) -> np.ndarray:
        """One footprint patch (rows, cols) for a single pose; see `footprints`."""
        return self.footprints(np.array([x]), np.array([y]), np.array([heading]), layout)[0]
