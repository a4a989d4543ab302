"""The shipped sources load as plain SB3 zips and carry complete model cards."""

import json

import numpy as np
import pytest
from stable_baselines3 import PPO

from carol import load_source
from offroad_sim.constants import POLICIES_DIR
from offroad_sim.env import OffroadNavEnv
from offroad_sim.sources.context_data import CONTEXT_TARGET_DIMS

SHIPPED = ("concrete", "grass", "concrete-seed1", "grass-seed1")
"""The sources of both training seeds (the benchmark's source pairs, offroad_sim.adaptation.protocol)."""


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_source_loads_and_acts_on_raw_observations(name):
    folder = POLICIES_DIR / name
    model = PPO.load(folder / "model.zip", device="cpu")
    env = OffroadNavEnv(terrain=json.loads((folder / "model_card.json").read_text())["terrain"])
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (2,)
    assert model.observation_space == env.observation_space
    source = load_source(folder)
    assert tuple(source.transition_model.target_dims) == CONTEXT_TARGET_DIMS
    prediction = source.transition_model.predict(obs[None], action[None].astype(np.float32))
    assert prediction.shape == (1, len(CONTEXT_TARGET_DIMS)) and np.all(np.isfinite(prediction))


@pytest.mark.parametrize("name", SHIPPED)
def test_model_card_is_complete(name):
    folder = POLICIES_DIR / name
    card = json.loads((folder / "model_card.json").read_text())
    for key in (
        "train_command",
        "seed",
        "timesteps",
        "train_wall_time_s",
        "evaluation",
        "transition_model",
        "versions",
        "git_commit",
    ):
        assert card.get(key) is not None, key
    results = card["evaluation"]["results"]
    assert set(results) == {"concrete", "grass", "rock"}
    assert card["evaluation"]["episodes_per_terrain"] >= 50
    assert card["versions"]["mujoco"].startswith("4.0") and card["versions"]["stable-baselines3"].startswith("2.9")
    for path in folder.iterdir():
        assert path.stat().st_size < 5 * 1024 * 1024, f"{path} is too large to ship"


@pytest.mark.parametrize("name", SHIPPED)
def test_source_was_trained_on_the_shipped_terrain_code(name):
    """A retrained encoder that changes the codes makes the shipped sources stale: the card says which."""
    from offroad_sim.terrain_code import load_shipped_encoder

    card = json.loads((POLICIES_DIR / name / "model_card.json").read_text())
    assert card["terrain_encoder"]["fingerprint"] == load_shipped_encoder().fingerprint


def test_the_benchmarks_source_pairs_load_with_their_own_terrain_transition_models():
    from offroad_sim.adaptation.protocol import SOURCE_SEEDS
    from offroad_sim.sources.loading import load_sources

    for pair in SOURCE_SEEDS.values():
        sources = load_sources(list(pair))
        assert [tuple(s.transition_model.target_dims) for s in sources] == [CONTEXT_TARGET_DIMS] * 2
