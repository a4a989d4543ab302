"""Env throughput against the raw physics limit of the same model, printed as JSON.

    python -m benchmarks.env_throughput [--terrain grass] [--steps 3000] [--seed 0]

env_steps_per_s: OffroadNavEnv.step with random actions in one process, resets included (footprint and
terrain code computed every step). physics_limit_steps_per_s: mj_step on the same model and state,
replayed from the exact states and controls the env visited in the same run (mj_setState, then the
same mj_step(nstep=n_substeps) call, only that timed), divided by n_substeps.
ratio = env / physics limit (target >= 0.8).
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from offroad_sim.env import OffroadNavEnv
from offroad_sim.scene import set_terrain
from offroad_sim.terrain_code import TerrainEncoder
from terrains import PRESETS, generate


def measure(terrain: str, steps: int, seed: int, encoder: TerrainEncoder | None = None) -> dict[str, float | int | str]:
    """Time `steps` random-action env steps, then replay their physics alone (see the module docstring).
    `encoder` replaces the env's default terrain encoder."""
    env = OffroadNavEnv(terrain=terrain, encoder=encoder)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    resets = 0
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
            resets += 1
    env_rate = steps / (time.perf_counter() - start)

    # Record the (state, control) before each step of an identical second run, then replay physics only.
    env.reset(seed=seed)
    model, data = env.model, env.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION | mujoco.mjtState.mjSTATE_WARMSTART  # bitwise-exact replay
    states = np.empty((steps, mujoco.mj_stateSize(model, spec)))
    controls = np.empty((steps, model.nu))
    terrain_at_step = []
    for i, action in enumerate(actions):
        mujoco.mj_getState(model, data, states[i], spec)
        terrain_at_step.append(env.terrain_spec)
        _, _, terminated, truncated, _ = env.step(action)
        controls[i] = data.ctrl  # what env.step commanded during its physics steps
        if terminated or truncated:
            env.reset()
    elapsed = 0.0
    current = None
    for state, control, terrain_spec in zip(states, controls, terrain_at_step, strict=True):
        if terrain_spec != current:  # the run changed terrain here: replay on the same heightfield
            set_terrain(model, terrain_spec, generate(terrain_spec))
            current = terrain_spec
        mujoco.mj_setState(model, data, state, spec)
        data.ctrl[:] = control
        start = time.perf_counter()
        mujoco.mj_step(model, data, nstep=env.n_substeps)
        elapsed += time.perf_counter() - start
    physics_rate = steps / elapsed
    return {
        "terrain": terrain,
        "env_steps": steps,
        "episodes_reset": resets,
        "n_substeps": env.n_substeps,
        "encoder": type(env.encoder).__name__,
        "env_steps_per_s": round(env_rate, 1),
        "physics_limit_steps_per_s": round(physics_rate, 1),
        "ratio": round(env_rate / physics_rate, 3),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--terrain", choices=sorted(PRESETS), default="grass", help="terrain preset")
    parser.add_argument("--steps", type=int, default=3000, help="env steps to time (positive)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and the random actions")
    args = parser.parse_args(argv)
    if args.steps <= 0:
        parser.error("--steps must be positive")
    np.random.seed(args.seed)
    print(json.dumps(measure(args.terrain, args.steps, args.seed)))


if __name__ == "__main__":
    main()
