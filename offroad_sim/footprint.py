"""Robot-centric, heading-aligned elevation footprint: the patch of terrain under and ahead of the car.

The patch is an image of the terrain seen from above with the car's forward direction pointing up:
`patch[r, c]` is the elevation (metres) relative to the terrain under the car, at forward offset
`FOOTPRINT.forward[r]` (row 0 farthest ahead) and lateral offset `FOOTPRINT.lateral[c]` (column 0 on the
car's left). Elevations are bilinear samples of the heightmap; points off the map take the nearest edge.
"""

from __future__ import annotations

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


class HeightmapSampler:
    """Bilinear elevation lookup on a heightmap whose centre is the world origin.

    Args:
        heights: (ny, nx) elevations in metres; row i is at y = -size_y/2 + i*cell, column j at
            x = -size_x/2 + j*cell (MuJoCo's heightfield convention).
        cell_size: grid spacing, metres.
    """

    def __init__(self, heights: np.ndarray, cell_size: float) -> None:
        self.heights = np.asarray(heights, dtype=np.float32)
        self.cell_size = float(cell_size)
        ny, nx = self.heights.shape
        self.half_extent = np.array([(nx - 1) * cell_size / 2, (ny - 1) * cell_size / 2])

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevation (metres) at world points (x, y), any matching shapes; clamped at the map's edge."""
        ny, nx = self.heights.shape
        u = np.clip((np.asarray(x) + self.half_extent[0]) / self.cell_size, 0, nx - 1)
        v = np.clip((np.asarray(y) + self.half_extent[1]) / self.cell_size, 0, ny - 1)
        j0 = np.minimum(u.astype(np.intp), nx - 2)
        i0 = np.minimum(v.astype(np.intp), ny - 2)
        fu, fv = u - j0, v - i0
        h = self.heights
        top = h[i0, j0] * (1 - fu) + h[i0, j0 + 1] * fu
        bottom = h[i0 + 1, j0] * (1 - fu) + h[i0 + 1, j0 + 1] * fu
        return top * (1 - fv) + bottom * fv

    def footprints(
        self, x: np.ndarray, y: np.ndarray, heading: np.ndarray, layout: FootprintLayout = FOOTPRINT
    ) -> np.ndarray:
        """Footprint patches for N poses: (N, rows, cols) float32 elevations relative to the ground at
        each pose. `x`, `y` in metres, `heading` in radians (yaw about world z), all shape (N,)."""
        x, y, heading = (np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (x, y, heading))
        fwd, lat = np.meshgrid(layout.forward, layout.lateral, indexing="ij")
        cos, sin = np.cos(heading)[:, None, None], np.sin(heading)[:, None, None]
        wx = x[:, None, None] + cos * fwd - sin * lat
        wy = y[:, None, None] + sin * fwd + cos * lat
        ground = self.height(x, y)[:, None, None]
        return (self.height(wx, wy) - ground).astype(np.float32)

    def footprint(self, x: float, y: float, heading: float, layout: FootprintLayout = FOOTPRINT) -> np.ndarray:
        """One footprint patch (rows, cols) for a single pose; see `footprints`."""
        return self.footprints(np.array([x]), np.array([y]), np.array([heading]), layout)[0]
