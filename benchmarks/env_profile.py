"""Where an OffroadNav env step spends its time: a cProfile summary of the env_throughput loop.

    python -m benchmarks.env_profile [--terrain grass] [--steps 3000] [--seed 0] [--top 25] [--out FILE [--force]]

Runs `--steps` random-action steps (resets included, as benchmarks.env_throughput) under cProfile and
prints the `--top` functions by own time, then one JSON line: total profiled seconds, the seconds inside
mj_step (physics) and the rest (the env's overhead). cProfile adds its own cost to every Python call, so the
overhead it shows is larger than the unprofiled one; compare profiles with profiles. Files of the
repository are named relative to it.
"""

from __future__ import annotations

import cProfile
import io
import json
import pstats
import sys
from pathlib import Path

import numpy as np

from benchmarks.env_throughput import env_parser
from offroad_sim.env import OffroadNavEnv
from runkit.cli import positive_int
from runkit.provenance import REPO_DIR


def profile(terrain: str, steps: int, seed: int, top: int) -> tuple[str, dict[str, float | int | str]]:
    """(the cProfile table, the JSON summary) of `steps` random-action steps on `terrain`."""
    env = OffroadNavEnv(terrain=terrain)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]

    def run() -> None:
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()

    profiler = cProfile.Profile()
    profiler.runcall(run)
    stats = pstats.Stats(profiler, stream=(table := io.StringIO()))
    stats.sort_stats("tottime").print_stats(top)
    physics = sum(t for (_, _, name), (_, _, t, _, _) in stats.stats.items() if "mujoco._functions.mj_step" in name)
    summary = {
        "terrain": terrain,
        "env_steps": steps,
        "profiled_s": round(stats.total_tt, 3),
        "mj_step_s": round(physics, 3),
        "overhead_s": round(stats.total_tt - physics, 3),
    }
    return table.getvalue().replace(f"{REPO_DIR}/", ""), summary


def main(argv: list[str] | None = None) -> None:
    parser = env_parser(__doc__, "env steps to profile")
    parser.add_argument("--top", type=positive_int, default=25, help="functions listed, by own time")
    parser.add_argument("--out", type=Path, help="also write the table and the JSON line to this file")
    parser.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    args = parser.parse_args(argv)
    if args.out is not None and args.out.exists() and not args.force:
        parser.error(f"{args.out} exists; pass --force to overwrite it")
    np.random.seed(args.seed)
    table, summary = profile(args.terrain, args.steps, args.seed, args.top)
    text = table + json.dumps(summary) + "\n"
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
