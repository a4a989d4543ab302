import numpy as np
import pytest

from terrains import HELDOUT_SEEDS, PRESETS, TRAINING_SEEDS, TerrainSpec, TerrainSpecError, get_preset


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
    ],
)
def test_spec_rejects_nonsense_with_a_clear_message(changes, message):
    with pytest.raises(TerrainSpecError, match=message):
        TerrainSpec(**{"kind": "grass", **changes})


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


def test_unknown_preset_lists_the_choices():
    with pytest.raises(ValueError, match="concrete, grass, rock"):
        get_preset("snow")
