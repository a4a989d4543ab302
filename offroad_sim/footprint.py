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

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevation (metres) at world points (x, y), any matching shapes; clamped at the map's edge."""
        ny, nx = self.heights.shape
        u = np.minimum(np.maximum((np.asarray(x) + self.half_extent[0]) / self.cell_size, 0.0), nx - 1.0001)
        v = np.minimum(np.maximum((np.asarray(y) + self.half_extent[1]) / self.cell_size, 0.0), ny - 1.0001)
        j0, i0 = u.astype(np.intp), v.astype(np.intp)
        fu, fv = u - j0, v - i0
        flat = self.heights.ravel()
        index = i0 * nx + j0
        h00, h01 = flat[index], flat[index + 1]
        h10, h11 = flat[index + nx], flat[index + nx + 1]
        return (h00 + (h01 - h00) * fu) * (1 - fv) + (h10 + (h11 - h10) * fu) * fv

    def footprints(
        self, x: np.ndarray, y: np.ndarray, heading: np.ndarray, layout: FootprintLayout = FOOTPRINT
    ) -> np.ndarray:
        """Footprint patches for N poses: (N, rows, cols) float32 elevations relative to the ground at
        each pose. `x`, `y` in metres, `heading` in radians (yaw about world z), all shape (N,)."""
        x, y, heading = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (x, y, heading))
        fwd, lat = _offsets(layout)
        cos, sin = np.cos(heading)[:, None], np.sin(heading)[:, None]
        h = self.height(x[:, None] + cos * fwd - sin * lat, y[:, None] + sin * fwd + cos * lat)
        return (h[:, :-1] - h[:, -1:]).reshape(len(x), layout.rows, layout.cols).astype(np.float32)

    def footprint(self, x: float, y: float, heading: float, layout: FootprintLayout = FOOTPRINT) -> np.ndarray:
        """One footprint patch (rows, cols) for a single pose; see `footprints`."""
        return self.footprints(np.array([x]), np.array([y]), np.array([heading]), layout)[0]
