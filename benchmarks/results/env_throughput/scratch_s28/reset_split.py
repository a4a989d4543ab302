"""Scratch (session 28, not a project command): the benchmark's loop (random actions, 3,000 steps) with each
reset split into the terrain draw (with and without a regeneration) and the settle's physics; microseconds per
env step, plus the settle's and the regeneration's own milliseconds. Run from the repository root with PYTHONPATH=.
"""

import json
import sys
import time

import mujoco

import offroad_sim.env as env_module
from offroad_sim.env import OffroadNavEnv


def measure(terrain: str, steps: int = 3000) -> dict:
    env = OffroadNavEnv(terrain=terrain)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    t = dict(draw=0.0, draw_regen=0.0, settle=0.0, total=0.0)
    n = dict(resets=0, regen=0, steps=steps)
    draw_terrain, mj_step = env._draw_terrain, mujoco.mj_step
    in_reset = False

    def timed_draw(new_geometry: bool) -> None:
        key = env.terrain_spec.geometry_key()
        start = time.perf_counter()
        draw_terrain(new_geometry)
        elapsed = time.perf_counter() - start
        if env.terrain_spec.geometry_key() != key:
            t["draw_regen"] += elapsed
            n["regen"] += 1
        else:
            t["draw"] += elapsed

    def timed_step(model, data, nstep=1):
        start = time.perf_counter()
        mj_step(model, data, nstep=nstep)
        if in_reset:
            t["settle"] += time.perf_counter() - start

    env._draw_terrain = timed_draw
    env_module.mujoco.mj_step = timed_step
    try:
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                in_reset = True
                start = time.perf_counter()
                env.reset()
                t["total"] += time.perf_counter() - start
                in_reset = False
                n["resets"] += 1
    finally:
        env_module.mujoco.mj_step = mj_step
    out = {k: round(v / steps * 1e6, 2) for k, v in t.items()}
    out.update(n, terrain=terrain, settle_ms_per_reset=round(t["settle"] / n["resets"] * 1e3, 3),
               regen_ms=round(t["draw_regen"] / max(1, n["regen"]) * 1e3, 2))  # fmt: skip
    return out


if __name__ == "__main__":
    for name in sys.argv[1:] or ["grass", "rock"]:
        print(json.dumps(measure(name)))
