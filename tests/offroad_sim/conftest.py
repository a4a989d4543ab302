import pytest

from terrains import TerrainSpec


@pytest.fixture
def slope_spec() -> TerrainSpec:
    """An 8 m x 4 m layout tall enough for a 30 degree ramp."""
    return TerrainSpec(kind="concrete", size_x=8.0, size_y=4.0, cell_size=0.05, height_scale=4.0, friction=0.9)


@pytest.fixture(scope="session")
def tiny_sources(tmp_path_factory):
    """Two untrained PPO policies (different seeds) on different terrains, with fitted transition models."""
    from stable_baselines3 import PPO

    from carol import Source, fit_transition_model, save_source
    from offroad_sim.driver import ScriptedDriver
    from offroad_sim.env import OffroadNavEnv
    from offroad_sim.sources.context_data import CONTEXT_TARGET_DIMS, collect_episodes

    root = tmp_path_factory.mktemp("sources")
    folders = []
    for name, terrain, seed in (("concrete", "concrete", 1), ("grass", "grass", 2)):
        env = OffroadNavEnv(terrain=terrain)
        model = PPO("MlpPolicy", env, seed=seed, n_steps=64, device="cpu")
        data, _ = collect_episodes(env, ScriptedDriver(noise_std=0.3, seed=seed).act, [0, 1], progress=False)
        transition, _ = fit_transition_model(
            data.obs, data.actions, data.next_obs, target_dims=CONTEXT_TARGET_DIMS, epochs=3, seed=seed
        )
        folders.append(save_source(Source(name, model, transition), root / name))
    return folders
