"""Random-action stress test of the physics: warnings and divergences per terrain, printed as JSON.

python -m benchmarks.physics_stability [--steps 100000] [--terrains concrete grass rock]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from tqdm import tqdm

from offroad_sim.env import OffroadNavEnv
from terrains import PRESETS


def stress(terrain: str, steps: int, seed: int) -> dict[str, object]:
    env = OffroadNavEnv(terrain=terrain)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    diverged = episodes = 0
    warnings = np.zeros_like(env.data.warning.number)
    start = time.perf_counter()
    for _ in tqdm(range(steps), desc=terrain, mininterval=5):
        _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
        diverged += info["physics_diverged"]
        if terminated or truncated:
            warnings += env.data.warning.number  # mj_resetData in reset clears the counters
            env.reset()
            episodes += 1
    warnings += env.data.warning.number
    return {
        "steps": steps,
        "episodes": episodes,
        "diverged": diverged,
        "seconds": round(time.perf_counter() - start, 1),
        "warnings": dict(
            zip(
                ["inertia", "contactfull", "cnstrfull", "badqpos", "badqvel", "badqacc", "badctrl"],
                warnings.tolist(),
                strict=True,
            )
        ),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=100_000, help="env steps per terrain")
    parser.add_argument("--seed", type=int, default=0, help="seed of env and actions")
    parser.add_argument("--terrains", nargs="+", choices=sorted(PRESETS), default=["concrete", "grass", "rock"])
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error("--steps must be positive")
    print(json.dumps({t: stress(t, args.steps, args.seed) for t in args.terrains}))


if __name__ == "__main__":
    main()
