"""The compiled heightmap sampler (offroad_sim.footprint) against the bilinear formula written out in numpy."""

from __future__ import annotations

import numpy as np
import pytest

from offroad_sim.footprint import FOOTPRINT, HeightmapSampler, sample_offsets
from terrains import generate, get_preset


def bilinear(heights: np.ndarray, cell: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Reference: elevation at world (x, y) on a centred grid, clamped at the edge, float64 throughout."""
    ny, nx = heights.shape
    u = np.clip((x + (nx - 1) * cell / 2) / cell, 0.0, nx - 1.0001)
    v = np.clip((y + (ny - 1) * cell / 2) / cell, 0.0, ny - 1.0001)
    col, row = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = u - col, v - row
    h = heights.astype(np.float64)
    top = h[row, col] * (1 - fu) + h[row, col + 1] * fu
    bottom = h[row + 1, col] * (1 - fu) + h[row + 1, col + 1] * fu
    return top * (1 - fv) + bottom * fv


@pytest.fixture(scope="module")
def terrain():
    spec = get_preset("rock").spec(seed=get_preset("rock").seeds[0])
    return generate(spec), spec.cell_size


def test_heights_match_the_formula_inside_and_beyond_the_map(terrain):
    heights, cell = terrain
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-12, 12, 5000), rng.uniform(-12, 12, 5000)  # the map is 20 m: some points lie off it
    sampler = HeightmapSampler(heights, cell)
    # the sampler takes the corner differences in float32 (as its numpy predecessor did): ~1e-8 m
    np.testing.assert_allclose(sampler.height(x, y), bilinear(heights, cell, x, y), rtol=0, atol=1e-7)
    assert sampler.height(x.reshape(50, 100), y.reshape(50, 100)).shape == (50, 100)
    assert np.ndim(sampler.height(np.array(1.0), np.array(2.0))) == 0
    # a grid node returns its stored height (row 7 at y = -10 + 7 cell, column 3 at x = -10 + 3 cell)
    node = sampler.height(np.array(-10.0 + 3 * cell), np.array(-10.0 + 7 * cell))
    assert node == pytest.approx(heights[7, 3], abs=1e-6)


def test_footprints_are_heading_aligned_samples_relative_to_the_ground_under_the_car(terrain):
    heights, cell = terrain
    sampler = HeightmapSampler(heights, cell)
    rng = np.random.default_rng(1)
    x, y, heading = rng.uniform(-9, 9, 40), rng.uniform(-9, 9, 40), rng.uniform(-np.pi, np.pi, 40)
    patches = sampler.footprints(x, y, heading)
    assert patches.shape == (40, FOOTPRINT.rows, FOOTPRINT.cols) and patches.dtype == np.float32
    forward, lateral = np.meshgrid(FOOTPRINT.forward, FOOTPRINT.lateral, indexing="ij")
    for k in range(40):
        c, s = np.cos(heading[k]), np.sin(heading[k])
        wx, wy = x[k] + c * forward - s * lateral, y[k] + s * forward + c * lateral
        expected = bilinear(heights, cell, wx, wy) - bilinear(heights, cell, x[k : k + 1], y[k : k + 1])
        np.testing.assert_allclose(patches[k], expected, rtol=0, atol=1e-6)  # float32 output
    np.testing.assert_array_equal(sampler.footprint(x[3], y[3], heading[3]), patches[3])


def test_a_footprint_is_the_point_sampler_at_its_world_points_bit_for_bit(terrain):
    """The footprint kernel (cells first in a SIMD loop, then the interpolations) computes every point exactly
    as `height` does, on and off the map: the same bits, on one machine."""
    heights, cell = terrain
    sampler = HeightmapSampler(heights, cell)
    fwd, lat = sample_offsets(FOOTPRINT)
    rng = np.random.default_rng(2)
    x, y, heading = rng.uniform(-12, 12, 60), rng.uniform(-12, 12, 60), rng.uniform(-4, 4, 60)
    poses = np.stack([x, y, np.cos(heading), np.sin(heading)], axis=1)
    patches = np.empty((60, FOOTPRINT.rows * FOOTPRINT.cols), dtype=np.float32)
    sampler.footprints_into(poses, patches)
    for (px, py, c, s), patch in zip(poses, patches, strict=True):
        elevation = sampler.height(c * fwd + px - s * lat, s * fwd + py + c * lat)  # the kernel's operation order
        np.testing.assert_array_equal(patch, (elevation[:-1] - elevation[-1]).astype(np.float32))
