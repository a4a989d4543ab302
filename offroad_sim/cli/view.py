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

from offroad_sim.cli.evaluate import add_run_arguments, check_run_args, evaluate, load_policy
from offroad_sim.viz import SPAWN, EpisodeRecorder
from runkit.cli import ArgumentParser
from runkit.errors import UsageError, fail


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.view", description=__doc__)
    add_run_arguments(parser, episodes=3)
    parser.add_argument(
        "--rerun",
        default=SPAWN,
        metavar="PATH.rrd|spawn",
        help="where the recording goes: 'spawn' opens a viewer, or saves under runs/rerun/ "
        "with a warning when there is no display; PATH.rrd writes that file",
    )
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        check_run_args(args, f"view-{args.terrain}")
        from offroad_sim.env import OffroadNavEnv

        env = OffroadNavEnv(terrain=args.terrain, friction=args.friction)
        act = load_policy(args.policy, env)
    except UsageError as err:
        fail(str(err))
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
