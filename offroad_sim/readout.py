"""The env's per-step readout, compiled: the car's kinematics, whether the state is valid, the footprint
patch and the proprioceptive observation entries, in one numba call (the terrain encoder then codes the
patch). Each quantity is computed by the same formula, in the same order, as its own function
(`offroad_sim.vehicle.Vehicle.kinematics`, `offroad_sim.footprint.HeightmapSampler.footprints`), so the
results are bitwise equal to calling those one by one.

numba's on-disk cache checks only this file's time stamp: after editing `footprint_of` or `read_kinematics`,
touch this file (or delete its __pycache__), or `read_step` keeps the old code compiled in.
tests/offroad_sim/test_readout.py compares the two paths bit for bit, so it fails when a stale cache gives
other bits.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from offroad_sim.footprint import footprint_of
from offroad_sim.vehicle import read_kinematics


@numba.njit(inline="always")
def _clip2(value: float) -> float:
    return min(2.0, max(-2.0, value))


@numba.njit(nogil=True, cache=True)
def state_valid(qpos: np.ndarray, qvel: np.ndarray, root_z: int, base_depth: float) -> bool:
    """False when a qpos or qvel entry is not finite or the chassis (qpos[root_z], metres) lies more than
    `base_depth` metres below zero (the heightfield's solid base): the state is broken."""
    for i in range(qpos.shape[0]):
        if not np.isfinite(qpos[i]):
            return False
    for i in range(qvel.shape[0]):
        if not np.isfinite(qvel[i]):
            return False
    return qpos[root_z] >= -base_depth


@numba.njit(nogil=True, cache=True)
def read_step(sensors: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, root_z: int, base_depth: float,
              at: np.ndarray, wheel_radius: float, flat: np.ndarray, grid: np.ndarray, fwd: np.ndarray,
              lat: np.ndarray, v_max: float, yaw_rate_scale: float, proprioception: np.ndarray,
              kinematics: np.ndarray, patch: np.ndarray, obs: np.ndarray) -> bool:  # fmt: skip
    """Read the state after a step's physics; False (and nothing written) when it is broken.

    Broken: `state_valid` is False. Otherwise writes `kinematics` (the `Kinematics`
    fields; `at`, `wheel_radius` as in `read_kinematics`), `patch` (1, rows * cols) float32, the footprint
    at the car's pose (`flat`, `grid`, `fwd`, `lat` as in `footprint_of`), and the observation entries at
    `proprioception` (offroad_sim.observation.PROPRIOCEPTION: speed, lateral speed, yaw rate, roll, pitch,
    wheel slip; speeds / `v_max` m/s, yaw rate / `yaw_rate_scale` rad/s). The terrain code and the heading
    error are the caller's.
    """
    if not state_valid(qpos, qvel, root_z, base_depth):
        return False
    read_kinematics(sensors, qvel, at, wheel_radius, kinematics)
    observe_kinematics(kinematics, flat, grid, fwd, lat, v_max, yaw_rate_scale, proprioception, patch, obs)
    return True


@numba.njit(nogil=True, cache=True)
def observe_kinematics(kinematics: np.ndarray, flat: np.ndarray, grid: np.ndarray, fwd: np.ndarray,
                       lat: np.ndarray, v_max: float, yaw_rate_scale: float, proprioception: np.ndarray,
                       patch: np.ndarray, obs: np.ndarray) -> None:  # fmt: skip
    """The writes of `read_step` for a car in state `kinematics`: the footprint `patch` and obs's entries
    at `proprioception`."""
    x, y, roll, pitch, heading = kinematics[0], kinematics[1], kinematics[3], kinematics[4], kinematics[5]
    speed, lateral, yaw_rate, rim = kinematics[6], kinematics[7], kinematics[8], kinematics[9]
    footprint_of(flat, grid, x, y, math.cos(heading), math.sin(heading), fwd, lat, patch[0])
    obs[proprioception[0]] = _clip2(speed / v_max)
    obs[proprioception[1]] = _clip2(lateral / v_max)
    obs[proprioception[2]] = _clip2(yaw_rate / yaw_rate_scale)
    obs[proprioception[3]] = math.sin(roll)
    obs[proprioception[4]] = math.sin(pitch)
    obs[proprioception[5]] = _clip2((rim - speed) / v_max)
