import json
import math

import numpy as np
import pytest

from terrains import HELDOUT_SEEDS, PRESETS, TRAINING_SEEDS, TerrainPreset, TerrainSpec, TerrainSpecError, get_preset
from terrains.friction import Split, Stripes, cell_centres, friction_at
from terrains.presets import SPLIT_BOUNDARY
from terrains.spec import MAX_FRICTION, MIN_FRICTION


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"size_x": 0.0}, "size_x must be positive"),
        ({"size_y": -3.0}, "size_y must be positive"),
        ({"cell_size": 0.0}, "cell_size must be positive"),
        ({"height_scale": -1.0}, "height_scale must be positive"),
        ({"friction": 0.0}, "friction must lie in"),
        ({"friction": 2.5}, "friction must lie in"),
        ({"cell_size": 2.0}, "resolution too small"),
        ({"kind": "lava"}, "unknown terrain kind"),
        ({"seed": -1}, "seed must be"),
        ({"params": {"not_a_param": 1.0}}, "unknown parameter"),
        # Non-finite or non-numeric fields never reach the generators or MuJoCo's heightfield.
        ({"size_x": math.inf}, "size_x must be a finite number, got inf"),
        ({"size_x": math.nan}, "size_x must be a finite number, got nan"),
        ({"size_y": -math.inf}, "size_y must be a finite number"),
        ({"cell_size": math.inf}, "cell_size must be a finite number"),
        ({"cell_size": math.nan}, "cell_size must be a finite number"),
        ({"height_scale": math.inf}, "height_scale must be a finite number"),
        ({"height_scale": math.nan}, "height_scale must be a finite number"),
        ({"friction": math.nan}, "friction must be a finite number, got nan"),
        ({"friction": math.inf}, "friction must be a finite number, got inf"),
        ({"size_x": True}, "size_x must be a finite number, got True"),
        ({"size_x": "20"}, "size_x must be a finite number, got '20'"),
        ({"friction": None}, "friction must be a finite number, got None"),
        ({"size_x": 1e200, "cell_size": 1e-200}, "resolution not representable"),
        ({"seed": True}, "seed must be a non-negative integer, got True"),
        ({"seed": 3.0}, "seed must be a non-negative integer, got 3.0"),
        ({"seed": np.int64(3)}, "seed must be a non-negative integer"),
        ({"seed": "3"}, "seed must be a non-negative integer"),
        ({"kind": ["grass"]}, "unknown terrain kind"),
        ({"params": {"hill_std": math.nan}}, "parameter 'hill_std' must be a finite number, got nan"),
        ({"params": {"hill_std": math.inf}}, "parameter 'hill_std' must be a finite number, got inf"),
        ({"params": {"hill_std": -math.inf}}, "parameter 'hill_std' must be a finite number"),
        ({"params": {"hill_std": "0.1"}}, "parameter 'hill_std' must be a finite number"),
        ({"params": {"hill_std": True}}, "parameter 'hill_std' must be a finite number"),
        # Generator ranges: divisors must be positive, spreads and heights non-negative, ranges ordered.
        ({"params": {"hill_wavelength_min": 0.0}}, "'hill_wavelength_min' must be positive"),
        ({"params": {"hill_wavelength_min": 12.0}}, "'hill_wavelength_min' .* must not exceed"),
        ({"params": {"hill_std": -0.1}}, "'hill_std' must be non-negative"),
        ({"params": {"bump_correlation": -1.0}}, "'bump_correlation' must be non-negative"),
    ],
)
def test_spec_rejects_nonsense_with_a_clear_message(changes, message):
    with pytest.raises(TerrainSpecError, match=message):
        TerrainSpec(**{"kind": "grass", **changes})


@pytest.mark.parametrize(
    ("kind", "params", "message"),
    [
        ("concrete", {"slab_ramp": 0.0}, "'slab_ramp' must be positive"),  # 0 would divide 0 by 0: NaN heights
        ("concrete", {"slab_height_min": 0.3}, "'slab_height_min' .* must not exceed 'slab_height_max'"),
        ("concrete", {"slabs_per_100m2": -1.0}, "'slabs_per_100m2' must be non-negative"),
        ("rock", {"rock_radius_min": -0.1}, "'rock_radius_min' must be positive"),
        ("rock", {"boulder_radius_min": 0.0}, "'boulder_radius_min' must be positive"),
        ("rock", {"boulder_radius_max": 0.1}, "'boulder_radius_min' .* must not exceed 'boulder_radius_max'"),
        ("rock", {"rock_height_min": -0.02}, "'rock_height_min' must be non-negative"),
        ("rock", {"base_wavelength_min": 0.0}, "'base_wavelength_min' must be positive"),
        ("rock", {"rough_std": -0.01}, "'rough_std' must be non-negative"),
    ],
)
def test_spec_rejects_generator_parameters_out_of_range(kind, params, message):
    with pytest.raises(TerrainSpecError, match=f"^kind '{kind}': parameter {message}"):
        TerrainSpec(kind=kind, params=params)


@pytest.mark.parametrize("changes", [{"friction": 9.0}, {"kind": "lava"}, {"seed": -1}, {"params": {"nope": 1.0}}])
def test_a_bad_spec_is_caught_by_except_value_error(changes):
    """What a user's `except ValueError` catches: every bad field, as the TerrainSpecError that names it."""
    try:
        TerrainSpec(**{"kind": "rock", **changes})
    except ValueError as error:
        assert type(error) is TerrainSpecError
    else:
        pytest.fail(f"{changes} was accepted")


def test_friction_range_is_min_to_max_friction_inclusive():
    assert 0 < MIN_FRICTION < min(p.friction_range[0] for p in PRESETS.values())
    assert TerrainSpec(kind="grass", friction=MIN_FRICTION).friction == MIN_FRICTION
    assert TerrainSpec(kind="grass", friction=MAX_FRICTION).friction == MAX_FRICTION
    assert TerrainSpec(kind="grass", friction=np.float32(0.5)).friction == np.float32(0.5)  # numpy reals pass
    with pytest.raises(TerrainSpecError, match=r"^friction must lie in \[0.05, 2\], got 1e-06$"):
        TerrainSpec(kind="grass", friction=1e-6)
    with pytest.raises(TerrainSpecError, match="friction must lie in"):
        TerrainSpec(kind="grass", friction=np.nextafter(MIN_FRICTION, 0))
    with pytest.raises(TerrainSpecError, match="friction must lie in"):
        TerrainSpec(kind="grass").replace(friction=np.nextafter(MAX_FRICTION, 3))


def test_spec_is_frozen_hashable_and_round_trips():
    spec = TerrainSpec(kind="rock", seed=7, friction=0.6, params={"boulders_per_100m2": 3.0})
    with pytest.raises(AttributeError):
        spec.seed = 8  # type: ignore[misc]
    assert TerrainSpec.from_dict(spec.to_dict()) == spec
    assert hash(spec) == hash(TerrainSpec.from_dict(spec.to_dict()))
    assert spec.resolved_params()["boulders_per_100m2"] == 3.0


def test_geometry_key_ignores_friction_but_not_shape():
    spec = TerrainSpec(kind="grass", seed=1, friction=0.4)
    assert spec.geometry_key() == spec.replace(friction=0.9).geometry_key()
    assert spec.geometry_key() != spec.replace(seed=2).geometry_key()
    assert spec.geometry_key() != spec.replace(params={"bump_std": 0.02}).geometry_key()


def test_shape_follows_size_and_cell():
    assert TerrainSpec(kind="grass", size_x=20, size_y=10, cell_size=0.05).shape == (201, 401)


def test_paper_presets_and_heldout_seed_disjointness():
    assert get_preset("concrete").friction_range == (0.9, 0.9)
    assert get_preset("grass").friction_range == (0.4, 0.4)
    assert get_preset("rock").friction_range == (0.57, 0.73)
    assert TRAINING_SEEDS.stop <= HELDOUT_SEEDS.start  # ranges: disjoint iff one ends before the other starts
    for preset in PRESETS.values():
        inside_training = preset.seeds.start >= TRAINING_SEEDS.start and preset.seeds.stop <= TRAINING_SEEDS.stop
        assert preset.heldout != inside_training
    assert get_preset("rock").heldout and not get_preset("grass").heldout


def test_heldout_friction_is_drawn_uniformly_in_range_and_seeded():
    preset = get_preset("rock")
    draws = [preset.sample_spec(np.random.default_rng(i)) for i in range(200)]
    frictions = np.array([s.friction for s in draws])
    assert frictions.min() >= 0.57 and frictions.max() <= 0.73
    assert frictions.std() > 0.03  # spread over the range, not a constant
    assert all(s.seed in HELDOUT_SEEDS for s in draws)
    assert preset.sample_spec(np.random.default_rng(5)) == preset.sample_spec(np.random.default_rng(5))


def test_a_fixed_friction_is_drawn_without_randomness_and_a_range_with_one_uniform():
    fixed, ranged = get_preset("grass"), get_preset("rock")
    base = fixed.spec(seed=0)
    rng, untouched = np.random.default_rng(3), np.random.default_rng(3)
    assert fixed.draw_friction(rng, base).friction == 0.4
    assert rng.random() == untouched.random()  # the stream did not move
    rng, reference = np.random.default_rng(4), np.random.default_rng(4)
    assert ranged.draw_friction(rng, base).friction == reference.uniform(0.57, 0.73)
    spec = ranged.sample_spec(np.random.default_rng(6))
    after_seed = _after_one_integer(np.random.default_rng(6), len(ranged.seeds))
    assert spec == ranged.draw_friction(after_seed, ranged.spec(seed=spec.seed))
    assert spec.friction_map == ()


def _after_one_integer(rng: np.random.Generator, bound: int) -> np.random.Generator:
    """`rng` after the geometry seed's draw (one integer below `bound`)."""
    rng.integers(bound)
    return rng


def test_unknown_preset_lists_the_choices():
    with pytest.raises(ValueError, match="concrete, grass, rock"):
        get_preset("snow")


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        ([[0.5, math.nan]], "finite numbers only"),
        ([[0.5, math.inf]], "finite numbers only"),
        ([[0.0, 0.5]], "must lie in"),
        ([[-0.4]], "must lie in"),
        ([[2.5]], "must lie in"),
        ([0.5, 0.6], "non-empty 2-D grid, got shape \\(2,\\)"),
        (np.full((2, 2, 2), 0.5), "non-empty 2-D grid"),
        ([[0.5, 0.6], [0.5]], "rows of equal length"),
        ([["0.5"]], "grid of numbers"),
        ([[True]], "grid of numbers"),
        (np.full((402, 1), 0.5), "finer than the heightmap's 401 x 401 samples"),
    ],
)
def test_a_bad_friction_map_is_rejected(grid, message):
    with pytest.raises(ValueError, match=message):
        TerrainSpec(kind="ridge", friction_map=grid)


def test_a_friction_map_round_trips_and_leaves_the_geometry_key():
    grid = np.array([[0.4, 0.9, 0.6], [0.5, 0.5, 2.0]])
    spec = TerrainSpec(kind="ridge", seed=4, friction_map=grid)
    np.testing.assert_array_equal(spec.friction_grid(), grid)
    assert TerrainSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
    assert hash(spec) == hash(spec.replace(friction_map=grid.tolist()))
    assert spec.geometry_key() == spec.replace(friction_map=()).geometry_key()
    assert spec.replace(friction_map=[]).friction_map == () and spec.replace(friction_map=[]).friction_grid() is None


MAP_PRESETS = [name for name, preset in PRESETS.items() if preset.friction_layout is not None]


def test_the_friction_map_presets_exist_and_are_held_out():
    assert set(MAP_PRESETS) == {"ridge-concrete-grass", "ridge-grass-concrete", "ridge-patches", "rock-patches"}
    assert all(get_preset(name).heldout for name in MAP_PRESETS)


@pytest.mark.parametrize("name", MAP_PRESETS)
def test_map_presets_draw_seeded_maps_of_their_two_frictions(name):
    preset = get_preset(name)
    specs = [preset.sample_spec(np.random.default_rng(i)) for i in range(30)]
    assert preset.sample_spec(np.random.default_rng(7)) == specs[7]
    for spec in specs:
        grid = spec.friction_grid()
        assert grid.shape == (1, 200) and set(np.unique(grid)) == {0.4, 0.9}
        assert spec.friction == pytest.approx(grid.mean())
    assert len({spec.friction_map for spec in specs}) > 1


@pytest.mark.parametrize(("name", "first", "second"), [("ridge-concrete-grass", 0.9, 0.4),
                                                        ("ridge-grass-concrete", 0.4, 0.9)])  # fmt: skip
def test_a_split_changes_friction_once_on_a_line_in_its_range(name, first, second):
    low, high = SPLIT_BOUNDARY
    for i in range(30):
        spec = get_preset(name).sample_spec(np.random.default_rng(i))
        x = cell_centres(spec)
        mu = spec.friction_grid()[0]
        assert (mu[x < low] == first).all() and (mu[x > high] == second).all()
        assert np.count_nonzero(np.diff(mu)) == 1


def test_stripes_alternate_with_widths_in_range():
    layout = Stripes((0.9, 0.4), (1.0, 2.0))
    spec = TerrainSpec(kind="ridge")
    for i in range(30):
        mu = layout.draw(np.random.default_rng(i), spec)[0]
        changes = np.flatnonzero(np.diff(mu))
        widths = np.diff(changes) * (spec.size_x / mu.size)  # the inner bands, whole
        assert ((widths >= 1.0 - 0.1 - 1e-9) & (widths <= 2.0 + 0.1 + 1e-9)).all()  # to a cell
        assert len(changes) >= 9  # 20 m of bands at most 2 m wide


def test_layouts_and_presets_reject_nonsense():
    with pytest.raises(ValueError, match="layout friction"):
        Split(0.9, 0.0, (-1.0, 1.0))
    with pytest.raises(ValueError, match="boundary"):
        Split(0.9, 0.4, (1.0, -1.0))
    with pytest.raises(ValueError, match="positive"):
        Stripes((0.9, 0.4), (0.0, 1.0))
    with pytest.raises(ValueError, match="span the layout"):
        TerrainPreset("x", "ridge", (0.4, 0.8), HELDOUT_SEEDS, "", friction_layout=Split(0.9, 0.4, (-1.0, 1.0)))


def test_friction_at_takes_the_cell_under_a_point_and_the_edge_cell_off_the_map():
    grid = np.array([[1.0, 2.0], [3.0, 4.0]])  # 10 m x 10 m cells on a 20 m map; row 0 at y < 0
    x = np.array([-9.0, 9.0, -9.0, 9.0, -50.0, 50.0, 0.0])
    y = np.array([-9.0, -9.0, 9.0, 9.0, 0.0, -50.0, 0.0])
    np.testing.assert_array_equal(friction_at(grid, 20.0, 20.0, x, y), [1, 2, 3, 4, 3, 2, 4])
