"""Robot-centric, heading-aligned elevation footprint: the patch of terrain under and ahead of the car.

The patch is an image of the terrain seen from above with the car's forward direction pointing up:
`patch[r, c]` is the elevation (metres) relative to the terrain under the car, at forward offset
`FOOTPRINT.forward[r]` (row 0 farthest ahead) and lateral offset `FOOTPRINT.lateral[c]` (column 0 on the
car's left). Elevations are bilinear samples of the heightmap; points off the map take the nearest edge.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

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
def _offsets(layout: FootprintLayout) -> tuple[np.ndarray, np.ndarray]:
    """(forward, lateral) offsets, metres, each (rows * cols + 1,): the samples in row-major order, then
    the car's own position (0, 0) whose elevation is the reference."""
    forward, lateral = np.meshgrid(layout.forward, layout.lateral, indexing="ij")
    return np.append(forward.ravel(), 0.0), np.append(lateral.ravel(), 0.0)


class HeightmapSampler:
    """Bilinear elevation lookup on a heightmap whose centre is the world origin.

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
        self._flat = self.heights.ravel()

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevation (metres) at world points (x, y), any matching shapes; clamped at the map's edge."""
        u, v = np.array(x, dtype=np.float64), np.array(y, dtype=np.float64)
        u += self.half_extent[0]
        u /= self.cell_size
        v += self.half_extent[1]
        v /= self.cell_size
        return self._bilinear(u, v)[()]

    def _bilinear(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Bilinear interpolation at grid coordinates u (column), v (row): float64 arrays, overwritten.

        Written for cheap numpy calls (it runs every env step): same-dtype operations only (mixed
        int/float32/float64 operands take numpy's slow casting loops), 1-D gathers.
        """
        ny, nx = self.heights.shape
        np.minimum(np.maximum(u, 0.0, out=u), nx - 1.0001, out=u)
        np.minimum(np.maximum(v, 0.0, out=v), ny - 1.0001, out=v)
        col, row = np.floor(u), np.floor(v)
        u -= col
        v -= row
        row *= nx
        row += col
        index = row.astype(np.intp).ravel()  # exact: integral values far below 2**53
        flat = self._flat
        h00, h01 = flat[index], flat[index + 1]
        index += nx
        h10, h11 = flat[index], flat[index + 1]
        top = (h01 - h00).astype(np.float64).reshape(u.shape)  # float32 differences, as float64
        top *= u
        top += h00.astype(np.float64).reshape(u.shape)
        bottom = (h11 - h10).astype(np.float64).reshape(u.shape)
        bottom *= u
        bottom += h10.astype(np.float64).reshape(u.shape)
        bottom *= v
        np.subtract(1.0, v, out=v)
        top *= v
        top += bottom
        return top

    def footprints(
        self, x: np.ndarray, y: np.ndarray, heading: np.ndarray, layout: FootprintLayout = FOOTPRINT
    ) -> np.ndarray:
        """Footprint patches for N poses: (N, rows, cols) float32 elevations relative to the ground at
        each pose. `x`, `y` in metres, `heading` in radians (yaw about world z), all shape (N,)."""
        x, y, heading = (np.atleast_1d(np.asarray(a, dtype=np.float64))[:, None] for a in (x, y, heading))
        fwd, lat = _offsets(layout)
        cos, sin = np.cos(heading), np.sin(heading)
        # World point = pose + R(heading) (fwd, lat), then grid coordinates; same rounding as `height`.
        u = cos * fwd
        u += x
        u -= sin * lat
        u += self.half_extent[0]
        u /= self.cell_size
        v = sin * fwd
        v += y
        v += cos * lat
        v += self.half_extent[1]
        v /= self.cell_size
        h = self._bilinear(u, v)
        return (h[:, :-1] - h[:, -1:]).reshape(len(x), layout.rows, layout.cols).astype(np.float32)

    def footprint(self, x: float, y: float, heading: float, layout: FootprintLayout = FOOTPRINT) -> np.ndarray:
        """One footprint patch (rows, cols) for a single pose; see `footprints`."""
        return self.footprints(np.array([x]), np.array([y]), np.array([heading]), layout)[0]
