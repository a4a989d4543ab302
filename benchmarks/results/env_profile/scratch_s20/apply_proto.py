"""Scratch (session 20): Vehicle.apply as one numba kernel; checks bitwise-equal controls over 200,000 random
commands and times both in a warm loop.

    PYTHONPATH=. python benchmarks/results/env_profile/scratch_s20/apply_proto.py
"""

import math
import timeit

import numba
import numpy as np

from offroad_sim import constants as C
from offroad_sim.env import OffroadNavEnv


@numba.njit(nogil=True)
def apply(ctrl, steer_ids, drive_ids, steer, speed, max_steer, wheelbase, track, wheel_radius):
    steer = max(-max_steer, min(max_steer, steer))
    if abs(steer) < 1e-4:
        ctrl[steer_ids[0]] = 0.0
        ctrl[steer_ids[1]] = 0.0
        for i in drive_ids:
            ctrl[i] = speed / wheel_radius
        return
    radius = wheelbase / math.tan(steer)
    half_track = track / 2
    ctrl[steer_ids[0]] = math.atan(wheelbase / (radius - half_track))
    ctrl[steer_ids[1]] = math.atan(wheelbase / (radius + half_track))
    left, right = speed * (1 - half_track / radius), speed * (1 + half_track / radius)
    ctrl[drive_ids[0]] = left / wheel_radius
    ctrl[drive_ids[1]] = right / wheel_radius
    ctrl[drive_ids[2]] = left / wheel_radius
    ctrl[drive_ids[3]] = right / wheel_radius


def compiled(vehicle, steer_ids, drive_ids, steer, speed):
    apply(vehicle.data.ctrl, steer_ids, drive_ids, steer, speed, C.MAX_STEER, C.WHEELBASE, C.TRACK, C.WHEEL_RADIUS)


if __name__ == "__main__":
    env = OffroadNavEnv(terrain="grass")
    env.reset(seed=0)
    vehicle, ctrl = env.vehicle, env.data.ctrl
    steer_ids, drive_ids = np.array(vehicle._steer_ids), np.array(vehicle._drive_ids)
    rng = np.random.default_rng(0)
    mismatches = 0
    for _ in range(200_000):
        steer, speed = float(rng.uniform(-0.6, 0.6)), float(rng.uniform(-1, 3))
        if rng.random() < 0.05:
            steer = 0.0
        vehicle.apply(steer, speed)
        python_ctrl = ctrl.copy()
        compiled(vehicle, steer_ids, drive_ids, steer, speed)
        mismatches += not np.array_equal(python_ctrl.view(np.int64), ctrl.view(np.int64))
    print("bitwise mismatches", mismatches)
    for name, call in (("python", lambda: vehicle.apply(0.3, 1.2)),
                       ("numba", lambda: compiled(vehicle, steer_ids, drive_ids, 0.3, 1.2))):
        print(name, min(timeit.repeat(call, number=20000, repeat=5)) / 20000 * 1e6, "us")
