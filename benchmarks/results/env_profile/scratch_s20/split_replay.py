"""Scratch (session 20, not a project command): benchmarks.env_throughput's loop with the env step split into
begin_step / physics / end_step / resets, each chunk's physics replayed right after it (the benchmark's
replay). Per env step, microseconds; ratio = replayed physics / the four parts.

    PYTHONPATH=. python benchmarks/results/env_profile/scratch_s20/split_replay.py grass rock
"""

import json
import sys
import time

import mujoco
import numpy as np

from offroad_sim.env import OffroadNavEnv

CHUNK = 100


def measure(terrain: str, steps: int, seed: int = 0) -> dict:
    env = OffroadNavEnv(terrain=terrain)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    model, data, replay = env.model, env.data, mujoco.MjData(env.model)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION | mujoco.mjtState.mjSTATE_WARMSTART
    states = np.empty((CHUNK, mujoco.mj_stateSize(model, spec)))
    controls = np.empty((CHUNK, model.nu))
    t = dict(begin=0.0, physics=0.0, end=0.0, reset=0.0, replay=0.0)
    pending = 0
    clock = time.perf_counter

    def replay_pending() -> float:
        elapsed = 0.0
        for state, control in zip(states[:pending], controls[:pending], strict=True):
            mujoco.mj_setState(model, replay, state, spec)
            replay.ctrl[:] = control
            start = clock()
            mujoco.mj_step(model, replay, nstep=env.n_substeps)
            elapsed += clock() - start
        return elapsed

    for action in actions:
        mujoco.mj_getState(model, data, states[pending], spec)
        a = clock()
        diverged = env.begin_step(action)
        b = clock()
        if not diverged:
            mujoco.mj_step(model, data, nstep=env.n_substeps)
        c = clock()
        _, _, terminated, truncated, _ = env.end_step()
        e = clock()
        t["begin"] += b - a
        t["physics"] += c - b
        t["end"] += e - c
        controls[pending] = data.ctrl
        pending += 1
        if terminated or truncated or pending == CHUNK:
            t["replay"] += replay_pending()
            pending = 0
        if terminated or truncated:
            a = clock()
            env.reset()
            t["reset"] += clock() - a
    t["replay"] += replay_pending()
    result = {k: round(v / steps * 1e6, 1) for k, v in t.items()}
    result["ratio"] = round(t["replay"] / (t["begin"] + t["physics"] + t["end"] + t["reset"]), 3)
    result["terrain"] = terrain
    return result


if __name__ == "__main__":
    for name in sys.argv[1:] or ["grass"]:
        print(json.dumps(measure(name, 3000)))
