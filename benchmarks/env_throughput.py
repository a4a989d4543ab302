"""Env throughput against the raw physics limit of the same model, printed as JSON.

    python -m benchmarks.env_throughput [--terrain grass] [--steps 3000] [--seed 0]

env_steps_per_s: OffroadNavEnv.step with random actions in one process, resets included (footprint and
terrain code computed every step). physics_limit_steps_per_s: mj_step on the same model and state,
replayed from the exact states and controls the env visited (mj_setState on a second MjData, then the
same mj_step(nstep=n_substeps) call, only that timed), divided by n_substeps. The replay runs chunk by
chunk, right after the env steps it replays (every CHUNK steps and at every reset), so that both rates
see the same machine conditions. ratio = env / physics limit (target >= 0.9).
"""

from __future__ import annotations

import json
import time

import mujoco
import numpy as np

from offroad_sim.env import OffroadNavEnv
from offroad_sim.terrain_code import TerrainEncoder
from runkit.cli import ArgumentParser, positive_int
from terrains import PRESETS, TerrainSpec

CHUNK = 100
"""Env steps between two replays."""


def measure(
    terrain: str | TerrainSpec, steps: int, seed: int, encoder: TerrainEncoder | None = None
) -> dict[str, float | int | str]:
    """Time `steps` random-action env steps and replay their physics alone (see the module docstring).
    `terrain`: a preset name or a fixed TerrainSpec (reported by its kind); `encoder` replaces the env's
    default terrain encoder."""
    env = OffroadNavEnv(terrain=terrain, encoder=encoder)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    model, data, replay = env.model, env.data, mujoco.MjData(env.model)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION | mujoco.mjtState.mjSTATE_WARMSTART  # bitwise-exact replay
    states = np.empty((CHUNK, mujoco.mj_stateSize(model, spec)))
    controls = np.empty((CHUNK, model.nu))
    env_time = physics_time = 0.0
    resets = pending = 0

    def replay_pending() -> float:
        elapsed = 0.0
        for state, control in zip(states[:pending], controls[:pending], strict=True):
            mujoco.mj_setState(model, replay, state, spec)
            replay.ctrl[:] = control
            start = time.perf_counter()
            mujoco.mj_step(model, replay, nstep=env.n_substeps)
            elapsed += time.perf_counter() - start
        return elapsed

    for action in actions:
        mujoco.mj_getState(model, data, states[pending], spec)
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        env_time += time.perf_counter() - start
        controls[pending] = data.ctrl  # what env.step commanded during its physics steps
        pending += 1
        if terminated or truncated or pending == CHUNK:
            physics_time += replay_pending()  # before a reset can change the terrain
            pending = 0
        if terminated or truncated:
            start = time.perf_counter()
            env.reset()
            env_time += time.perf_counter() - start
            resets += 1
    physics_time += replay_pending()
    env_rate, physics_rate = steps / env_time, steps / physics_time
    return {
        "terrain": terrain if isinstance(terrain, str) else terrain.kind,
        "env_steps": steps,
        "episodes_reset": resets,
        "n_substeps": env.n_substeps,
        "encoder": type(env.encoder).__name__,
        "env_steps_per_s": round(env_rate, 1),
        "physics_limit_steps_per_s": round(physics_rate, 1),
        "ratio": round(env_rate / physics_rate, 3),
    }


def env_parser(description: str | None, steps: str) -> ArgumentParser:
    """The parser of an env benchmark: --terrain, --steps (`steps`: what they are), --seed."""
    parser = ArgumentParser(description=description)
    parser.add_argument("--terrain", choices=sorted(PRESETS), default="grass", help="terrain preset")
    parser.add_argument("--steps", type=positive_int, default=3000, help=steps)
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and the random actions")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = env_parser(__doc__, "env steps to time").parse_args(argv)
    np.random.seed(args.seed)
    print(json.dumps(measure(args.terrain, args.steps, args.seed)))


if __name__ == "__main__":
    main()
