"""Scratch (session 27, not a project command): warm-loop costs of parts of the env step, microseconds per call
(timeit, best of 5 x 20,000 calls), on a grass env after reset(seed=0); end_step runs here without physics in
between, on the same state. Run from the repository root with PYTHONPATH=."""

import timeit

import mujoco
import numpy as np

from offroad_sim.env import OffroadNavEnv


def cost(stmt: str, names: dict, n: int = 20_000) -> float:
    return min(timeit.repeat(stmt, globals=names, number=n, repeat=5)) / n * 1e6


if __name__ == "__main__":
    env = OffroadNavEnv(terrain="grass")
    env.reset(seed=0)
    names = {"env": env, "a": env.action_space.sample(), "np": np, "w": env.data.warning.number,
             "obs": np.empty(env.observation_space.shape, np.float32),
             "q": int(mujoco.mjtWarning.mjWARN_BADQPOS), "v": int(mujoco.mjtWarning.mjWARN_BADQVEL),
             "acc": int(mujoco.mjtWarning.mjWARN_BADQACC)}
    for label, stmt in [("_divergence_warnings", "env._divergence_warnings()"),
                        ("the same from a cached view", "int(w[q]) + int(w[v]) + int(w[acc])"),
                        ("np.asarray(action)", "np.asarray(a, dtype=np.float64)"),
                        ("begin_step", "env.begin_step(a)"),
                        ("end_step (no physics)", "env.end_step()"),
                        ("_read_observation", "env._read_observation(obs)"),
                        ("_info", "env._info(env._last_pose, diverged=False)")]:
        print(f"{label}: {cost(stmt, names):.2f} us")
