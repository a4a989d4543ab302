"""Env steps per second of one CarRacing process with each observation (the rendering's cost)."""

from __future__ import annotations

import os
import time
from typing import Any

from experiments.carracing.env import make_car_racing
from experiments.carracing.transitions import explorer


def steps_per_second(observation: str, steps: int, seed: int = 0) -> float:
    """Env steps per second of ``steps`` explorer steps at friction 1.0 (resets included)."""
    env = make_car_racing(1.0, observation=observation)  # type: ignore[arg-type]
    policy = explorer(seed)
    obs, _ = env.reset(seed=seed)
    start = time.perf_counter()
    for k in range(steps):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        if terminated or truncated:
            obs, _ = env.reset(seed=seed + k + 1)
    return steps / (time.perf_counter() - start)


def measure(steps: int) -> dict[str, Any]:
    """Steps per second of both observations, with the machine's load when measured."""
    rates = {observation: round(steps_per_second(observation, steps), 1) for observation in ("pixels", "features")}
    return {"steps": steps, "steps_per_second": rates, "load_average_1min": round(os.getloadavg()[0], 2),
            "cpus": os.cpu_count()}  # fmt: skip
