"""Scratch (session 28): session-27 (75e1948) Vehicle.apply vs the compiled write_controls: bitwise
controls over 200,000 commands, warm timing. Needs make_old.sh; run from the repository root with PYTHONPATH=."""

import sys
import timeit

sys.path.insert(0, "benchmarks/results/env_throughput/scratch_s28")
import numpy as np
import vehicle_old

from offroad_sim.env import OffroadNavEnv

env = OffroadNavEnv("grass")
env.reset(seed=0)
new = env.vehicle
old = vehicle_old.Vehicle(env.model, env.data)
ctrl = env.data.ctrl
rng = np.random.default_rng(0)
mism = 0
for k in range(200_000):
    steer, speed = float(rng.uniform(-0.7, 0.7)), float(rng.uniform(-1, 3))
    if k % 20 == 0:
        steer = 0.0
    if k % 37 == 0:
        steer = float(rng.uniform(-1e-4, 1e-4))
    old.apply(steer, speed)
    a = ctrl.copy()
    ctrl[:] = np.nan
    new.apply(steer, speed)
    mism += not np.array_equal(a.view(np.int64), ctrl.view(np.int64))
print("bitwise mismatches", mism, "/ 200000")
for name, v in (("old", old), ("new", new), ("old", old), ("new", new)):
    print(name, round(min(timeit.repeat(lambda v=v: v.apply(0.3, 1.2), number=20000, repeat=5)) / 20000 * 1e6, 3), "us")
