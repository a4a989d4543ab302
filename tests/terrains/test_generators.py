import subprocess
import sys

import numpy as np
import pytest

from terrains import GENERATORS, HeightmapCache, TerrainSpec, generate, get_preset

KINDS = sorted(GENERATORS)


@pytest.mark.parametrize("kind", KINDS)
def test_heightmap_contract(kind):
    spec = TerrainSpec(kind=kind, seed=3)
    h = generate(spec)
    assert h.dtype == np.float32 and h.shape == spec.shape
    assert h.min() == 0.0 and h.max() <= spec.height_scale
    assert np.all(np.isfinite(h))


@pytest.mark.parametrize("kind", KINDS)
def test_same_spec_bitwise_identical_other_seed_differs(kind):
    spec = TerrainSpec(kind=kind, seed=11)
    assert generate(spec).tobytes() == generate(TerrainSpec(kind=kind, seed=11)).tobytes()
    assert not np.array_equal(generate(spec), generate(spec.replace(seed=12)))


@pytest.mark.parametrize("kind", KINDS)
def test_default_parameters_never_clip_at_height_scale(kind):
    for seed in range(12):
        spec = TerrainSpec(kind=kind, seed=seed)
        assert generate(spec).max() < spec.height_scale, f"{kind} seed {seed} reaches the clip"


def _slopes_deg(spec):
    gy, gx = np.gradient(generate(spec).astype(np.float64), spec.cell_size)
    return np.degrees(np.arctan(np.hypot(gx, gy)))


def test_kinds_have_their_character():
    rock, grass, concrete = (_slopes_deg(TerrainSpec(kind=k, seed=4)) for k in ("rock", "grass", "concrete"))
    # Rock fields have steep rock faces that rolling grass and concrete lack.
    assert (rock > 35).mean() > 5 * max((grass > 35).mean(), (concrete > 35).mean(), 1e-4)

    # Grass carries small bumps: its surface is rougher at cell scale than the smooth concrete.
    def roughness(kind):
        h = generate(TerrainSpec(kind=kind, seed=4)).astype(np.float64)
        return np.abs(np.diff(h, n=2, axis=1)).mean()

    assert roughness("grass") > 1.5 * roughness("concrete")


def _ridge_only(seed):
    """A `ridge` map without its rolling ground and bumps, so that every metre of it is the ridge."""
    spec = TerrainSpec(kind="ridge", seed=seed, params={"base_std": 0.0, "bump_std": 0.0})
    return spec, generate(spec).astype(np.float64)


def _height_at(spec, h, x, y):
    """The sample of `h` nearest to world (x, y), metres."""
    return h[round((y + spec.size_y / 2) / spec.cell_size), round((x + spec.size_x / 2) / spec.cell_size)]


def test_the_ridge_crosses_the_route_with_the_drawn_height_and_slope_and_has_an_end_to_drive_around():
    from terrains.generators import GENERATORS

    p = GENERATORS["ridge"].defaults
    x0, y0, xg, yg = GENERATORS["ridge"].route
    for seed in range(10):
        spec, h = _ridge_only(seed)
        crest = _height_at(spec, h, 0.0, 0.0)  # the crest passes over the origin
        assert p["ridge_height_min"] - 0.01 <= crest <= p["ridge_height_max"] + 0.01, seed
        assert _height_at(spec, h, x0, y0) < 0.02 and _height_at(spec, h, xg, yg) < 0.02, seed  # on the flat
        gy, gx = np.gradient(h, spec.cell_size)
        steepest = np.degrees(np.arctan(np.hypot(gx, gy).max()))
        assert p["ridge_slope_min"] - 0.5 <= steepest <= p["ridge_slope_max"] + 0.5, (seed, steepest)
        # the crest crosses every row (y) within +-20 degrees of the y axis; past an end inside the map a
        # whole row stays low (a crest spanning the map would keep every row's maximum near `crest`)
        assert h.max(axis=1).min() < 0.3 * crest, seed


def test_no_rock_or_boulder_reaches_the_routes_start_or_goal():
    from terrains.generators import GENERATORS, ROUTE_CLEARANCE

    x0, y0, xg, yg = GENERATORS["rock"].route
    for seed in range(5):
        spec = TerrainSpec(kind="rock", seed=seed)
        h = generate(spec)
        bare = generate(spec.replace(params={"rocks_per_100m2": 0.0, "boulders_per_100m2": 0.0}))
        xs = np.linspace(-spec.size_x / 2, spec.size_x / 2, spec.shape[1])
        ys = np.linspace(-spec.size_y / 2, spec.size_y / 2, spec.shape[0])
        xx, yy = np.meshgrid(xs, ys)
        for x, y in ((x0, y0), (xg, yg)):
            disc = np.hypot(xx - x, yy - y) < ROUTE_CLEARANCE
            assert np.array_equal(h[disc], bare[disc]), seed
        assert not np.array_equal(h, bare)


def test_rock_field_has_hundreds_of_rocks_and_some_boulders():
    spec = TerrainSpec(kind="rock", seed=9)
    p = spec.resolved_params()
    area = spec.size_x * spec.size_y / 100
    assert p["rocks_per_100m2"] * area >= 200
    h = generate(spec)
    base = generate(spec.replace(params={"rocks_per_100m2": 0.0, "boulders_per_100m2": 0.0}))
    # Boulders stand well above the base: tall enough to force a 1/10-scale car around them.
    assert (h - base).max() > 0.25


def test_cache_round_trip(tmp_path):
    cache = HeightmapCache(tmp_path)
    spec = TerrainSpec(kind="grass", seed=5, friction=0.4)
    first = cache.get(spec)
    assert cache.path(spec).exists()
    assert np.array_equal(first, generate(spec))
    assert np.array_equal(cache.get(spec.replace(friction=0.9)), first)  # friction does not change geometry
    assert len(list(tmp_path.iterdir())) == 1


def test_terrains_imports_neither_offroad_sim_nor_carol():
    code = (
        "import sys, terrains; terrains.generate(terrains.TerrainSpec(kind='rock')); "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('offroad_sim', 'carol')]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("kind", KINDS)
def test_generator_ranges_accept_the_defaults_and_name_every_parameter(kind):
    gen = GENERATORS[kind]
    assert gen.check(gen.defaults) is None
    declared = set(gen.positive) | set(gen.non_negative) | {name for pair in gen.ordered for name in pair}
    assert declared <= set(gen.defaults)


@pytest.mark.parametrize("kind", KINDS)
def test_extreme_valid_parameters_still_give_finite_maps(kind):
    gen = GENERATORS[kind]
    # Every non-negative parameter at 0, every positive one tiny: the edges of the accepted ranges.
    params = {name: 0.0 for name in gen.non_negative}
    params.update({name: 1e-3 for name in gen.positive})
    params.update({high: max(params.get(low, gen.defaults[low]), 1e-3) for low, high in gen.ordered})
    h = generate(TerrainSpec(kind=kind, seed=1, size_x=4.0, size_y=4.0, params=params))
    assert np.isfinite(h).all() and h.min() == 0.0


def test_non_finite_heights_never_leave_a_generator():
    from terrains.generators import _finish

    spec = TerrainSpec(kind="grass", size_x=2.0, size_y=2.0)
    h = np.zeros(spec.shape)
    h[3, 4] = np.nan
    with pytest.raises(ValueError, match="non-finite heights"):
        _finish(spec, h)


def test_compiled_hills_and_waves_equal_the_formulas_evaluated_on_the_full_grid():
    """The kernels skip far cells (HILL_CUTOFF) and split each wave's sine; both change nothing beyond float64
    rounding of the direct full-grid sums."""
    from terrains.generators import _axes, stamp_hills, undulation

    spec = get_preset("grass").spec(seed=3)
    xx, yy = np.meshgrid(*_axes(spec))
    h = np.zeros(spec.shape)
    stamp_hills(spec, np.random.default_rng(7), h, 12, (0.4, 0.9), (22.0, 42.0), (1.0, 4.0))
    rng, expected = np.random.default_rng(7), np.zeros(spec.shape)
    for _ in range(12):
        cx, cy = rng.uniform(-spec.size_x / 2, spec.size_x / 2), rng.uniform(-spec.size_y / 2, spec.size_y / 2)
        top = rng.uniform(0.4, 0.9)
        sigma = top * np.exp(-0.5) / np.tan(np.radians(rng.uniform(22.0, 42.0)))
        sigma_long, angle = sigma * rng.uniform(1.0, 4.0), rng.uniform(0, np.pi)
        u = (xx - cx) * np.cos(angle) + (yy - cy) * np.sin(angle)
        v = -(xx - cx) * np.sin(angle) + (yy - cy) * np.cos(angle)
        expected += top * np.exp(-0.5 * ((u / sigma_long) ** 2 + (v / sigma) ** 2))
    np.testing.assert_allclose(h, expected, rtol=0, atol=1e-12)

    waves = undulation(spec, np.random.default_rng(8), 0.1, 3.0, 9.0)
    rng, expected = np.random.default_rng(8), np.zeros(spec.shape)
    heading, wavelength = rng.uniform(0, np.pi, 8), rng.uniform(3.0, 9.0, 8)
    phase, weight = rng.uniform(0, 2 * np.pi, 8), rng.uniform(0.5, 1.0, 8)
    for th, lam, ph, w in zip(heading, wavelength, phase, weight, strict=True):
        expected += w * np.sin(2 * np.pi * (xx * np.cos(th) + yy * np.sin(th)) / lam + ph)
    expected *= 0.1 / np.sqrt(np.sum(weight**2) / 2)
    np.testing.assert_allclose(waves, expected, rtol=0, atol=1e-12)


def _stamp_rocks_one_by_one(spec, rng, h, count, radius, height, clear=()):
    """Reference: each rock drawn and stamped with numpy in turn (the plain loop that `stamp_rocks` must equal)."""
    ny, nx = spec.shape
    cell = spec.cell_size
    for _ in range(count):
        cx, cy = rng.uniform(0, nx - 1), rng.uniform(0, ny - 1)
        a = rng.uniform(*radius) / cell
        b = a / rng.uniform(1.0, 1.8)
        top, angle, sharpness = rng.uniform(*height), rng.uniform(0, np.pi), rng.uniform(0.5, 1.0)
        x, y = cx * cell - spec.size_x / 2, cy * cell - spec.size_y / 2
        if any(np.hypot(x - px, y - py) < r_clear + a * cell for px, py, r_clear in clear):
            continue
        r = int(np.ceil(a)) + 1
        c0, c1 = max(int(cx) - r, 0), min(int(cx) + r + 1, nx)
        r0, r1 = max(int(cy) - r, 0), min(int(cy) + r + 1, ny)
        cols, rows = np.meshgrid(np.arange(c0, c1) - cx, np.arange(r0, r1) - cy)
        u = cols * np.cos(angle) + rows * np.sin(angle)
        v = -cols * np.sin(angle) + rows * np.cos(angle)
        q = 1.0 - (u / a) ** 2 - (v / b) ** 2
        dome = top * np.clip(q, 0.0, None) ** sharpness
        base = h[int(np.clip(round(cy), 0, ny - 1)), int(np.clip(round(cx), 0, nx - 1))]
        window = h[r0:r1, c0:c1]
        np.maximum(window, np.where(q > 0, base + dome, -np.inf), out=window)


@pytest.mark.parametrize("cell_size", [0.05, 0.1])
def test_rocks_stamped_at_once_equal_rocks_stamped_one_by_one_bit_for_bit(cell_size):
    """stamp_rocks draws and shapes every rock in one pass, then merges them in order: the same float64
    map and the same generator state as drawing and stamping each rock in turn (rocks overlap, some fall
    in the clear discs, some reach over the map's edge)."""
    from terrains.generators import stamp_rocks

    spec = get_preset("rock").spec(seed=2).replace(cell_size=cell_size)
    for seed in range(3):
        ground = np.random.default_rng(seed).normal(0.0, 0.05, spec.shape)
        maps, states = [], []
        for stamp in (stamp_rocks, _stamp_rocks_one_by_one):
            h, rng = ground.copy(), np.random.default_rng(seed)
            stamp(spec, rng, h, 300, (0.1, 1.0), (0.05, 0.5), ((-6.0, 0.0, 0.5), (6.0, 0.0, 0.5)))
            stamp(spec, rng, h, 40, (0.5, 3.0), (0.2, 0.8))
            maps.append(h)
            states.append(rng.random())
        np.testing.assert_array_equal(maps[0].view(np.uint64), maps[1].view(np.uint64))
        assert states[0] == states[1] and not np.array_equal(maps[0], ground)


@pytest.mark.parametrize("radius", [(1.0, 0.5), (0.1, float("inf")), (float("nan"), 1.0)])
def test_stamp_rocks_refuses_a_reversed_or_infinite_range(radius):
    from terrains.generators import stamp_rocks

    spec = get_preset("rock").spec(seed=0)
    with pytest.raises(ValueError, match="rock radius range must be finite with low <= high"):
        stamp_rocks(spec, np.random.default_rng(0), np.zeros(spec.shape), 3, radius, (0.1, 0.2))
