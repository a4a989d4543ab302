"""Drive a few episodes with a policy and record them for the Rerun viewer.

    python -m offroad_sim.view --terrain rock --policy policies/grass [--episodes 3] [--rerun spawn] [--force]

--rerun spawn (the default) opens a viewer when a display exists; otherwise, or with --rerun PATH.rrd,
the recording is saved to a file: open it with `rerun PATH.rrd` (docs/viz.md). Episode i starts from
env.reset(seed=seed_offset + i), as in offroad_sim.evaluate. Every argument is checked before any work
starts (bad input: one line `error: ...`, exit code 2); an existing --rerun file is kept unless --force.
"""

from __future__ import annotations

import argparse
import sys

from offroad_sim.cli.common import add_rerun_argument
from offroad_sim.cli.evaluate import add_run_arguments, checked_env_and_policy, evaluate
from offroad_sim.viz import SPAWN, EpisodeRecorder
from runkit.cli import ArgumentParser


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.view", description=__doc__)
    add_run_arguments(parser, episodes=3)
    add_rerun_argument(parser, "the episodes", default=SPAWN)
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    env, act = checked_env_and_policy(args, f"view-{args.terrain}")
    with EpisodeRecorder(args.rerun, f"view-{args.terrain}", args.mesh_cell) as recorder:
        results = evaluate(env, act, args.episodes, args.seed_offset, recorder, progress=not args.no_progress)
    for r in results:
        print(
            f"seed {r.seed}: {r.outcome} after {r.steps} steps ({r.time:.1f} s), "
            f"max |roll| {r.max_abs_roll:.1f} deg, max |pitch| {r.max_abs_pitch:.1f} deg"
        )
    if recorder.path is not None:
        print(
            f"recording: {recorder.path} (open with `rerun {recorder.path}`; see docs/viz.md)",
            file=sys.stderr,
        )


if __name__ == "__main__":
    main()
