"""The compiled per-step readout (offroad_sim.readout) against the quantities written out in Python, and its
broken-state test."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from offroad_sim import constants as C
from offroad_sim import observation
from offroad_sim.env import OffroadNavEnv
from offroad_sim.footprint import sample_offsets
from offroad_sim.readout import read_step


@pytest.fixture(scope="module")
def driven_env():
    env = OffroadNavEnv(terrain="rock")
    env.reset(seed=1)
    for _ in range(20):  # moving, turning, on rough ground
        env.step(np.array([0.4, 0.8], dtype=np.float32))
    return env


def _read(env: OffroadNavEnv, qpos: np.ndarray, qvel: np.ndarray):
    kinematics = np.full(10, -7.0)
    patch = np.full((1, env.encoder.layout.rows * env.encoder.layout.cols), -7.0, dtype=np.float32)
    obs = np.full(observation.OBS_DIM, -7.0, dtype=np.float32)
    fwd, lat = sample_offsets(env.encoder.layout)
    valid = read_step(env.data.sensordata, qpos, qvel, env.vehicle.root_qpos + 2, C.TERRAIN_BASE_DEPTH,
                      env.vehicle.kinematics_at, C.WHEEL_RADIUS, env._sampler.flat, env._sampler.grid, fwd, lat,
                      env.config.v_max, observation.YAW_RATE_SCALE, np.array(observation.PROPRIOCEPTION),
                      kinematics, patch, obs)  # fmt: skip
    return valid, kinematics, patch, obs


def test_kinematics_footprint_and_proprioception_match_the_formulas(driven_env):
    env, data = driven_env, driven_env.data
    valid, kinematics, patch, obs = _read(env, data.qpos, data.qvel)
    assert valid
    sensor = {short: data.sensor(name).data for short, name in C.SENSORS.items()}
    w, x, y, z = sensor["orientation"]
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(2 * (w * y - z * x))
    heading = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    wheels = [data.joint(name).qvel[0] for name in C.DRIVE_JOINTS]
    speed, lateral = sensor["velocimeter"][:2]
    expected = [*sensor["position"], roll, pitch, heading, speed, lateral, sensor["gyro"][2],
                np.mean(wheels) * C.WHEEL_RADIUS]  # fmt: skip
    np.testing.assert_allclose(kinematics, expected, rtol=0, atol=1e-12)
    assert abs(speed) > 0.2 and abs(sensor["gyro"][2]) > 0.1  # the car moves and turns: the test means something
    footprint = env._sampler.footprint(kinematics[0], kinematics[1], kinematics[5], env.encoder.layout)
    np.testing.assert_array_equal(patch[0], footprint.ravel())
    v_max = env.config.v_max
    clip = lambda value: np.clip(value, -2.0, 2.0)  # noqa: E731
    proprioception = {
        observation.SPEED: clip(speed / v_max),
        observation.LATERAL_SPEED: clip(lateral / v_max),
        observation.YAW_RATE: clip(sensor["gyro"][2] / observation.YAW_RATE_SCALE),
        observation.ROLL: math.sin(roll),
        observation.PITCH: math.sin(pitch),
        observation.WHEEL_SLIP: clip((expected[9] - speed) / v_max),
    }
    for index, value in proprioception.items():
        assert obs[index] == pytest.approx(value, abs=1e-6)
    untouched = [i for i in range(observation.OBS_DIM) if i not in proprioception]
    assert (obs[untouched] == -7.0).all()  # the terrain code and the heading error are the caller's


@pytest.mark.parametrize("broken", ["nan qpos", "inf qvel", "below the base"])
def test_a_broken_state_is_reported_and_nothing_is_written(driven_env, broken):
    qpos, qvel = driven_env.data.qpos.copy(), driven_env.data.qvel.copy()
    if broken == "nan qpos":
        qpos[-1] = np.nan
    elif broken == "inf qvel":
        qvel[0] = np.inf
    else:
        qpos[driven_env.vehicle.root_qpos + 2] = -C.TERRAIN_BASE_DEPTH - 0.01
    valid, kinematics, patch, obs = _read(driven_env, qpos, qvel)
    assert not valid
    assert (kinematics == -7.0).all() and (patch == -7.0).all() and (obs == -7.0).all()


def test_the_env_step_reports_a_state_broken_by_its_physics_as_diverged():
    env = OffroadNavEnv(terrain="grass")
    env.reset(seed=0)
    env.begin_step(np.zeros(2, dtype=np.float32))
    mujoco.mj_step(env.model, env.data, nstep=env.n_substeps)
    env.data.qvel[0] = np.nan  # as if the physics had blown up without raising a warning
    obs, reward, terminated, _, info = env.end_step()
    assert terminated and info["physics_diverged"] and np.isfinite(obs).all()
