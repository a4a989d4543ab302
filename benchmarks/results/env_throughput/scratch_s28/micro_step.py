"""Scratch (session 28; needs make_old.sh; PYTHONPATH=.): warm-loop cost of the step's Python pieces that session
28 changed, session-27 env (env_old.py) against the working tree's, microseconds per call (best of 5 x 50,000,
alternating): the divergence-warning sum, and begin_step with a float32 action (its conversion, the controls and
the warning sum)."""

import sys
import timeit

import numpy as np

sys.path.insert(0, "benchmarks/results/env_throughput/scratch_s28")
import env_old  # noqa: E402
import inference_old  # noqa: E402

from offroad_sim.env import OffroadNavEnv  # noqa: E402


def cost(call, n: int = 50_000) -> float:
    return min(timeit.repeat(call, number=n, repeat=5)) / n * 1e6


if __name__ == "__main__":
    envs = {"old": env_old.OffroadNavEnv("grass", encoder=inference_old.load_shipped_encoder()),
            "new": OffroadNavEnv("grass")}  # fmt: skip
    for env in envs.values():
        env.reset(seed=0)
    action = np.array([0.3, 0.6], dtype=np.float32)
    for _ in range(2):
        for name, env in envs.items():
            print(f"{name}: _divergence_warnings {cost(env._divergence_warnings):.3f} us, "
                  f"begin_step {cost(lambda env=env: env.begin_step(action)):.3f} us")  # fmt: skip
