"""OffroadNav: the Gymnasium contract, determinism, rewards, robustness."""

import copy
import os
import pickle
import subprocess
import sys

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import offroad_sim  # noqa: F401  (registers the env id)
from offroad_sim.config import OffroadNavConfig
from offroad_sim.env import REWARD_TERMS, OffroadNavEnv
from terrains import HELDOUT_SEEDS, TRAINING_SEEDS, TerrainSpec

PRESETS = ("concrete", "grass", "rock")


@pytest.mark.parametrize("terrain", [*PRESETS, "ridge-patches"])
def test_gymnasium_and_sb3_env_checkers_pass(terrain):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(offroad_sim.ENV_ID, terrain=terrain)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(OffroadNavEnv(terrain=terrain), warn=True)


def _rollout(env, seed, steps=200):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    trace = [(obs.copy(), 0.0, info["distance_to_goal"])]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
        trace.append((obs.copy(), reward, info["distance_to_goal"], info["roll"], info["pitch"]))
        if terminated or truncated:
            obs, info = env.reset()
    return trace


def test_same_seed_same_trajectory_different_seed_different_start():
    first = _rollout(OffroadNavEnv(terrain="grass"), seed=42)
    second = _rollout(OffroadNavEnv(terrain="grass"), seed=42)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:] == b[1:]
    env = OffroadNavEnv(terrain="grass")
    _, info_a = env.reset(seed=1)
    _, info_b = env.reset(seed=2)
    assert not np.allclose(info_a["position"], info_b["position"])


def test_seeded_reset_is_independent_of_history():
    env = OffroadNavEnv(terrain="rock")
    obs_fresh, info_fresh = env.reset(seed=9)
    for _ in range(25):
        env.step(env.action_space.sample())
    env.reset()
    obs_again, info_again = env.reset(seed=9)
    np.testing.assert_array_equal(obs_fresh, obs_again)
    assert info_fresh["terrain_seed"] == info_again["terrain_seed"]
    assert info_fresh["friction"] == info_again["friction"]


def test_reward_terms_sum_to_reward_and_info_is_complete():
    env = OffroadNavEnv(terrain="rock")
    env.reset(seed=3)
    seen = set()
    for _ in range(150):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        terms = [info[f"reward_{t}"] for t in REWARD_TERMS]
        assert reward == pytest.approx(sum(terms))
        seen |= {t for t in REWARD_TERMS if info[f"reward_{t}"] != 0}
        for key in ("is_success", "roll", "pitch", "distance_to_goal", "friction", "friction_under_wheels",
                    "terrain_kind", "physics_diverged"):  # fmt: skip
            assert key in info
        assert 0.57 <= info["friction"] <= 0.73 and info["terrain_kind"] == "rock"
        assert info["friction_under_wheels"] == info["friction"]  # no friction map: one friction everywhere
        if terminated or truncated:
            env.reset()
    assert "progress" in seen


def test_presets_draw_geometry_from_their_seed_pools():
    for terrain, pool in (("grass", TRAINING_SEEDS), ("rock", HELDOUT_SEEDS)):
        env = OffroadNavEnv(terrain=terrain)
        seeds = {env.reset(seed=s)[1]["terrain_seed"] for s in range(5)}
        assert all(s in pool for s in seeds) and len(seeds) == 5


def test_friction_override_and_full_spec():
    env = gym.make(offroad_sim.ENV_ID, terrain="grass", friction=0.6)
    assert env.reset(seed=0)[1]["friction"] == 0.6
    spec = TerrainSpec(kind="rock", seed=123, friction=0.5)
    env = OffroadNavEnv(terrain=spec)
    for s in range(3):
        info = env.reset(seed=s)[1]
        assert (info["terrain_seed"], info["friction"], info["terrain_kind"]) == (123, 0.5, "rock")
    with pytest.raises(ValueError, match="friction"):
        OffroadNavEnv(terrain="grass", friction=3.0)
    with pytest.raises(ValueError, match="choose one of"):
        OffroadNavEnv(terrain="lava")


def test_a_friction_override_changes_only_the_friction():
    """The override replaces the drawn friction: every draw after it (the start-goal pair, the next geometry)
    is that of the same seed without it."""
    pairs = tuple((-3.0, float(k), 3.0, float(-k)) for k in range(-3, 4))
    config = OffroadNavConfig(terrain_resample_every=2, start_goal_pairs=pairs)
    plain = OffroadNavEnv(terrain="rock", config=config)
    forced = OffroadNavEnv(terrain="rock", friction=0.3, config=config)
    for seed in (0, 1):
        episodes = [(plain.reset(seed=seed)[1], forced.reset(seed=seed)[1])]
        episodes += [(plain.reset()[1], forced.reset()[1]) for _ in range(5)]
        for a, b in episodes:
            assert b["friction"] == 0.3 and 0.57 <= a["friction"] <= 0.73
            assert a["terrain_seed"] == b["terrain_seed"]
            np.testing.assert_array_equal(a["goal"], b["goal"])
        assert len({info["terrain_seed"] for info, _ in episodes}) == 3


def test_a_preset_draws_a_new_friction_every_episode_on_a_kept_geometry():
    env = OffroadNavEnv(terrain="rock", config=OffroadNavConfig(terrain_resample_every=4))
    infos = [env.reset(seed=0)[1]] + [env.reset()[1] for _ in range(3)]
    assert len({info["terrain_seed"] for info in infos}) == 1
    assert len({info["friction"] for info in infos}) == 4


def test_an_action_steps_alike_whatever_its_type():
    """Arrays of any float or int dtype, lists and tuples step as the float64 array of the same values."""
    action = np.array([0.25, -0.5])
    kinds = [action.astype(np.float32), action.astype(np.float16), action.astype(np.longdouble), action.tolist(),
             tuple(action.tolist()), np.array([1, -1]), np.array([[0.25], [-0.5]])[:, 0]]  # fmt: skip
    for other in kinds:
        reference, env = OffroadNavEnv(terrain="concrete"), OffroadNavEnv(terrain="concrete")
        reference.reset(seed=0)
        env.reset(seed=0)
        expected = np.asarray(other, dtype=np.float64)
        for _ in range(3):
            np.testing.assert_array_equal(env.step(other)[0], reference.step(expected)[0])


@pytest.mark.parametrize("bad", [[np.nan, 0.0], [0.0, np.inf], [0.5]])
def test_bad_actions_raise(bad):
    env = OffroadNavEnv(terrain="concrete")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(bad))


def test_divergence_is_detected_and_never_silently_reset():
    env = OffroadNavEnv(terrain="concrete")
    obs, _ = env.reset(seed=0)
    env.data.qvel[:] = 1e12  # beyond mjMAXVAL: MuJoCo warns and resets the state inside mj_step
    obs_after, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert info["physics_diverged"] and terminated and not truncated
    assert info["reward_diverged"] == env.config.rewards.diverged
    np.testing.assert_array_equal(obs_after, obs)  # the last valid observation, not the teleported state


def test_step_divergence_is_sticky_until_the_next_reset():
    env = OffroadNavEnv(terrain="concrete")
    env.reset(seed=0)
    env.data.qvel[:] = 1e12
    obs, *_ = env.step(np.zeros(2))
    time_after = env.data.time
    for _ in range(2):  # stepping on after termination never simulates MuJoCo's reset state
        obs_again, _, terminated, _, info = env.step(np.array([0.5, 1.0]))
        assert terminated and info["physics_diverged"] and info["reward_diverged"] == env.config.rewards.diverged
        np.testing.assert_array_equal(obs_again, obs)
    assert env.data.time == time_after
    _, info = env.reset(seed=1)
    assert not info["physics_diverged"]
    assert not env.step(np.zeros(2))[4]["physics_diverged"]


@pytest.mark.parametrize("terrain", PRESETS)
def test_normal_reset_reports_no_divergence(terrain):
    env = OffroadNavEnv(terrain=terrain)
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert info["physics_diverged"] is False and env.observation_space.contains(obs)
    assert env.reset()[1]["physics_diverged"] is False


def _break_settle(env, how):
    """Make the next reset's settle phase fail in one way; returns nothing (patches env.vehicle.place)."""
    place = env.vehicle.place

    def broken(x, y, z, heading):
        if how == "huge_velocity":  # MuJoCo's BADQVEL: it resets the state inside mj_step
            place(x, y, z, heading)
            env.data.qvel[:] = 1e12
        elif how == "below_terrain":  # through the heightfield: free fall, no warning
            place(x, y, -1.0, heading)
        elif how == "teleported":  # lands 3 m from where the env dropped it, no warning
            place(x + 3.0, y, z + 1.0, heading)
        elif how == "off_map":
            place(1e3, y, z, heading)

    env.vehicle.place = broken


@pytest.mark.parametrize("how", ["huge_velocity", "below_terrain", "teleported", "off_map"])
def test_reset_divergence_is_flagged_and_the_next_step_terminates(how):
    env = OffroadNavEnv(terrain="grass")
    _break_settle(env, how)
    obs, info = env.reset(seed=4)
    assert info["physics_diverged"] is True
    kinds = [mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC]
    warned = sum(int(env.data.warning.number[int(w)]) for w in kinds) > 0
    assert warned == (how == "huge_velocity")  # the other three are caught without any MuJoCo warning
    # The observation is that of the intended drop pose: valid, at rest.
    assert env.observation_space.contains(obs) and obs[-1] == 0.0
    assert np.isfinite(info["position"]).all() and info["speed"] == 0.0
    time_after_reset = env.data.time
    for _ in range(2):
        obs_step, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert terminated and not truncated and info["physics_diverged"]
        assert info["reward_diverged"] == env.config.rewards.diverged and reward == pytest.approx(
            sum(info[f"reward_{t}"] for t in REWARD_TERMS)
        )
        np.testing.assert_array_equal(obs_step, obs)
    assert env.data.time == time_after_reset  # never stepped the broken state


def test_reset_divergence_at_a_friction_below_the_floor_is_flagged():
    from benchmarks.physics_stability import _force_friction

    env = OffroadNavEnv(terrain="grass")
    _force_friction(env, 1e-5)  # below MIN_FRICTION, bypassing TerrainSpec's validation
    flagged = 0
    for seed in range(6):
        _, info = env.reset(seed=seed)
        if info["physics_diverged"]:
            flagged += 1
            assert env.step(np.zeros(2))[2]
    assert flagged >= 3  # about 80% of settles diverge at mu = 1e-5 (docs/soak.md)


def test_goal_reached_is_a_success():
    env = OffroadNavEnv(terrain="concrete", config=OffroadNavConfig(goal_radius=50.0))
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(np.zeros(2))
    assert terminated and info["is_success"] and info["reward_goal"] == env.config.rewards.goal


def test_time_limit_truncates_with_timeout_term():
    env = OffroadNavEnv(terrain="concrete", config=OffroadNavConfig(time_limit=0.5))
    env.reset(seed=0)
    for _ in range(5):
        _, _, terminated, truncated, info = env.step(np.array([0.0, -1.0]))
    assert truncated and not terminated and info["reward_timeout"] == env.config.rewards.timeout


@pytest.mark.parametrize("terrain", ["grass", "ridge-patches"])
def test_env_pickles_and_continues_identically(terrain):
    """A copy writes its own model's wheel friction too: on stripes the two would part if it did not."""
    env = OffroadNavEnv(terrain=terrain)
    env.reset(seed=5)
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(40):
        a = env.step(np.array([0.1, 0.8]))
        b = clone.step(np.array([0.1, 0.8]))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1] and a[4]["friction_under_wheels"] == b[4]["friction_under_wheels"]
    np.testing.assert_array_equal(clone.reset()[0], env.reset()[0])  # the same geometry kept, the same draws


@pytest.mark.parametrize("copy_env", [lambda env: pickle.loads(pickle.dumps(env)), copy.deepcopy])
def test_a_copied_env_watches_its_own_physics(copy_env):
    """A copy reads its own MjData (the env keeps views of it), so it sees its own divergence warnings."""
    env = OffroadNavEnv(terrain="concrete")
    env.reset(seed=0)
    clone = copy_env(env)
    clone.data.qvel[:] = 1e12  # MuJoCo's BADQVEL in the copy's physics: it resets the copy's state
    assert clone.step(np.zeros(2))[4]["physics_diverged"]
    assert not env.step(np.zeros(2))[4]["physics_diverged"]


def test_works_in_subproc_vec_env():
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    def make(rank):
        return lambda: OffroadNavEnv(terrain="grass")

    sub = SubprocVecEnv([make(0), make(1)])
    dummy = DummyVecEnv([make(0), make(1)])
    try:
        sub.seed(7)
        dummy.seed(7)
        np.testing.assert_array_equal(sub.reset(), dummy.reset())
        actions = np.array([[0.2, 0.4], [-0.2, 0.8]], dtype=np.float32)
        for _ in range(5):
            obs_s, rew_s, _, _ = sub.step(actions)
            obs_d, rew_d, _, _ = dummy.step(actions)
        np.testing.assert_array_equal(obs_s, obs_d)
        np.testing.assert_array_equal(rew_s.astype(np.float32), rew_d)  # DummyVecEnv buffers in float32
    finally:
        sub.close()


def test_import_has_no_side_effects(tmp_path):
    code = (
        "import offroad_sim, offroad_sim.env; env = offroad_sim.env.OffroadNavEnv('rock'); env.reset(seed=0); "
        "env.data.qvel[:] = 1e12; env.step([0, 0])"
    )
    subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        check=True,
        capture_output=True,
        env={**os.environ, "PYTHONPATH": os.getcwd()},
    )
    assert list(tmp_path.iterdir()) == []  # in particular no MUJOCO_LOG.TXT despite a warning


def test_no_physics_warnings_under_random_driving():
    for terrain in PRESETS:
        env = OffroadNavEnv(terrain=terrain)
        env.reset(seed=0)
        rng = np.random.default_rng(1)
        for _ in range(600):
            _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
            assert not info["physics_diverged"]
            if terminated or truncated:
                env.reset()
        assert env.data.warning.number.sum() == 0, (terrain, env.data.warning.number)


@pytest.mark.slow
@pytest.mark.parametrize("terrain", PRESETS)
def test_no_physics_warnings_in_100k_random_steps(terrain):
    from benchmarks.physics_stability import stress

    report = stress(terrain, 100_000, seed=0)
    assert report["diverged"] == 0 and sum(report["warnings"].values()) == 0, report


def test_soak_of_a_few_thousand_steps_has_no_failures():
    from benchmarks.soak import FAILURE_KEYS, failure_counts, soak

    report = soak(steps=3600, workers=1, seed=0, reset_prob=0.005)
    assert report["steps"] == 3600 and report["resets"] > 18 and report["seeded_resets"] > 18
    assert len(report["per_condition"]) == 18  # 3 presets x (MIN, own, MAX friction) x (uniform, bang-bang)
    assert all(row["steps"] == 200 for row in report["per_condition"])
    assert failure_counts(report) == {} and report["failures"] == 0, report
    assert all(report[key] == 0 for key in FAILURE_KEYS)
    assert set(report["mujoco_warnings"]) == {"inertia", "contactfull", "cnstrfull", "badqpos", "badqvel",
                                              "badqacc", "badctrl"}  # fmt: skip
    assert report["min_clearance_m"] > 0.0  # the chassis never went into the ground


def test_soak_cli_defaults_and_output_file(tmp_path, capsys):
    import json

    from benchmarks.soak import main, plan

    with pytest.raises(SystemExit) as exit_help:
        main(["--help"])
    assert exit_help.value.code == 0
    help_text = capsys.readouterr().out
    assert "default: 1000000" in help_text and "--workers" in help_text and "--force" in help_text
    out = tmp_path / "soak.json"
    out.write_text("{}")
    with pytest.raises(SystemExit) as refused:
        main(["--steps", "18", "--workers", "1", "--json", str(out)])
    assert refused.value.code == 2 and "--force" in capsys.readouterr().err
    assert out.read_text() == "{}"
    assert main(["--steps", "18", "--workers", "1", "--json", str(out), "--force"]) == 0
    report = json.loads(out.read_text())
    assert report["steps"] == 18 and report["failures"] == 0 and report["command"].endswith("--force")
    # The job plan covers every step exactly once, whatever the chunking.
    assert sum(job["steps"] for job in plan(1_000_000, 10_000)) == 1_000_000
    assert sum(job["steps"] for job in plan(37, 2)) == 37


def test_a_kind_with_a_route_starts_on_it_where_the_map_holds_it_and_anywhere_inside_otherwise():
    """`ridge` and `rock` start at (-6, 0) with the goal at (6, 0) on the presets' 20 m maps; a map too small
    for the route (6 m) falls back to the random start inside the map instead of placing the car off it."""
    from terrains import GENERATORS

    env = OffroadNavEnv(terrain="rock")
    _, info = env.reset(seed=3)
    assert np.allclose(info["position"][:2], GENERATORS["rock"].route[:2], atol=0.05)
    assert np.allclose(info["goal"], GENERATORS["rock"].route[2:])
    small = OffroadNavEnv(terrain=TerrainSpec(kind="rock", seed=3, size_x=6.0, size_y=6.0))
    for seed in range(3):
        _, info = small.reset(seed=seed)
        assert not info["physics_diverged"] and np.all(np.abs(info["position"][:2]) <= 2.0)
