"""Heightmap -> triangle mesh in world metres and MuJoCo's heightfield convention (trimesh for files).

Sample (row i, column j) of a heightmap becomes the vertex (x, y, z) = (-size_x/2 + j * cell,
-size_y/2 + i * cell, heights[i, j]): the geometry of a MuJoCo heightfield geom at the origin whose
elevation is `heights` (see offroad_sim.scene). Each grid cell is split along the same diagonal MuJoCo
uses, from (i, j) to (i + 1, j + 1), so at full resolution the mesh surface is the collision surface.

The mesh is built with numpy as a `HeightfieldMesh` and becomes a `trimesh.Trimesh` with `to_trimesh()`;
trimesh (and the scipy and networkx it imports, about a second) is imported only there, so a caller that
only needs the arrays (the Rerun recorder) does not pay for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from terrains.generators import generate
from terrains.spec import TerrainSpec

if TYPE_CHECKING:
    import trimesh

KIND_COLORS: dict[str, tuple[tuple[int, int, int], tuple[int, int, int]]] = {
    "concrete": ((120, 120, 118), (205, 203, 196)),
    "grass": ((46, 92, 34), (150, 190, 90)),
    "rock": ((88, 72, 58), (196, 182, 160)),
}
"""Per terrain kind: the RGB colour of the lowest and of the highest ground."""
DEFAULT_COLORS = ((90, 90, 90), (220, 220, 220))
"""Low and high RGB colours of a kind missing from KIND_COLORS."""


@dataclass(frozen=True)
class HeightfieldMesh:
    """A triangle mesh of a heightfield's top surface.

    Attributes:
        vertices: (n, 3) float64 world positions, metres.
        faces: (m, 3) int64 vertex indices, counter-clockwise seen from above (normals point up).
        normals: (n, 3) float64 unit vertex normals from the heightmap gradient.
        colors: (n, 4) uint8 RGBA vertex colours.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    colors: np.ndarray

    def to_trimesh(self) -> trimesh.Trimesh:
        """The same mesh as a trimesh.Trimesh (vertex order kept), e.g. to `.export()` as glb, obj or ply."""
        import trimesh

        return trimesh.Trimesh(
            vertices=self.vertices,
            faces=self.faces,
            vertex_normals=self.normals,
            vertex_colors=self.colors,
            process=False,
        )


def grid_indices(n: int, stride: int) -> np.ndarray:
    """Every `stride`-th index of 0..n-1, always including the last one (so the mesh keeps the map's
    full extent)."""
    if stride < 1:
        raise ValueError(f"stride must be a positive integer, got {stride}")
    idx = np.arange(0, n, stride)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def vertex_colors(kind: str, z: np.ndarray) -> np.ndarray:
    """RGBA uint8 colours (len(z), 4): the kind's low colour at the lowest vertex, blending linearly to its
    high colour at the highest."""
    low, high = (np.array(c, dtype=np.float32) for c in KIND_COLORS.get(kind, DEFAULT_COLORS))
    span = float(z.max() - z.min())
    t = ((z - z.min()) / span if span > 0 else np.zeros_like(z)).astype(np.float32)[:, None]
    rgb = low + t * (high - low)
    return np.concatenate([rgb, np.full((len(z), 1), 255.0)], axis=1).round().astype(np.uint8)


def heightfield_mesh(
    heights: np.ndarray, size_x: float, size_y: float, stride: int = 1, kind: str = ""
) -> HeightfieldMesh:
    """The top surface of a heightfield as a Trimesh.

    Args:
        heights: elevations (ny, nx) in metres; row i lies at y = -size_y/2 + i * size_y / (ny - 1),
            column j at x = -size_x/2 + j * size_x / (nx - 1).
        size_x, size_y: the map's extent in metres, centred on the origin.
        stride: keep every stride-th row and column (plus the last), a decimation by stride**2.
        kind: terrain kind choosing the vertex colours (see KIND_COLORS).

    Returns:
        The mesh, with vertex normals from the heightmap gradient and RGBA vertex colours.
    """
    ny, nx = heights.shape
    rows, cols = grid_indices(ny, stride), grid_indices(nx, stride)
    z = np.asarray(heights, dtype=np.float64)[np.ix_(rows, cols)]
    x = -size_x / 2 + cols * (size_x / (nx - 1))
    y = -size_y / 2 + rows * (size_y / (ny - 1))
    xx, yy = np.meshgrid(x, y)
    vertices = np.stack([xx.ravel(), yy.ravel(), z.ravel()], axis=1)

    index = np.arange(len(rows) * len(cols)).reshape(len(rows), len(cols))
    v00, v01 = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    v10, v11 = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    faces = np.concatenate([np.stack([v00, v01, v11], axis=1), np.stack([v00, v11, v10], axis=1)])

    dz_dy, dz_dx = np.gradient(z, y, x)
    normals = np.stack([-dz_dx.ravel(), -dz_dy.ravel(), np.ones(z.size)], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return HeightfieldMesh(vertices, faces, normals, vertex_colors(kind, z.ravel()))


def terrain_mesh(spec: TerrainSpec, heights: np.ndarray | None = None, stride: int = 1) -> HeightfieldMesh:
    """The mesh of terrain `spec` (its heightmap is generated unless `heights` is given)."""
    if heights is None:
        heights = generate(spec)
    if heights.shape != spec.shape:
        raise ValueError(f"heightmap shape {heights.shape} does not match the spec's {spec.shape}")
    return heightfield_mesh(heights, spec.size_x, spec.size_y, stride=stride, kind=spec.kind)
