"""Evaluate any policy on any terrain preset: success rate, |roll|, |pitch| and time to goal.

    python -m offroad_sim.evaluate --policy policies/grass --terrain rock --episodes 50 [--seed-offset K]
        [--friction F] [--json] [--rerun runs/eval.rrd | --rerun spawn] [--force]

Episode i starts from env.reset(seed=seed_offset + i), and policies act deterministically, so a fixed
command prints the same numbers every time. From Python: offroad_sim.evaluation (env_and_policy, evaluate,
report).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from offroad_sim import evaluation
from offroad_sim.cli.common import (
    FRICTION,
    RERUN_SPAWN,
    add_rerun_argument,
    check_preset,
    check_rerun_target,
    check_source_folders,
)
from offroad_sim.display import has_display
from offroad_sim.episodes import Policy
from offroad_sim.evaluation import ONLINE, SCRIPTED, env_and_policy, online_folders, policy_path, view_episodes
from offroad_sim.viz import MESH_CELL, default_recording_path
from runkit.cli import ArgumentParser, check_output_file, nonnegative_int, positive_float, positive_int
from runkit.errors import UsageError, fail
from terrains import PRESETS


def add_run_arguments(parser: argparse.ArgumentParser, episodes: int, outputs: str = "--rerun file") -> None:
    """The flags evaluate and view share (`episodes` is the default episode count; `outputs` names what
    --force overwrites)."""
    parser.add_argument("--policy", required=True, help="a source folder containing model.zip (e.g. policies/grass), "
                        f"an SB3 PPO .zip, '{SCRIPTED}' for the scripted pure-pursuit driver, or "
                        f"'{ONLINE}DIR,DIR' for CARoL online: the mixture of those source folders under online "
                        "weights (temperature 0.1, half-life 10 steps; docs/results/online.md)")  # fmt: skip
    parser.add_argument("--terrain", required=True, help=f"terrain preset: {', '.join(PRESETS)}")
    parser.add_argument("--episodes", type=positive_int, default=episodes, help="number of episodes")
    parser.add_argument("--seed-offset", type=nonnegative_int, default=0,
                        help="episode i uses env.reset(seed=SEED_OFFSET + i)")  # fmt: skip
    parser.add_argument("--friction", type=FRICTION, default=None, help="override the preset's tire-terrain "
                        f"friction, in {FRICTION.interval} (default: the preset's)")  # fmt: skip
    parser.add_argument("--mesh-cell", type=positive_float, default=MESH_CELL, help="grid spacing of the recorded "
                        "terrain mesh in metres (0.05 = full heightfield resolution, about 8 MB per "
                        "terrain)")  # fmt: skip
    parser.add_argument("--force", action="store_true", help=f"overwrite an existing {outputs}")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def check_run_args(args: argparse.Namespace, name: str) -> None:
    """UsageError on bad shared flags, before any work starts; creates nothing. `name` is the recording's name
    (`--rerun spawn` without a display saves to default_recording_path(name))."""
    check_preset(args.terrain)
    if args.policy.startswith(ONLINE):
        check_source_folders(online_folders(args.policy), "--policy")
    else:
        policy_path(args.policy)
    check_rerun_target(args.rerun, args.force)
    if args.rerun == RERUN_SPAWN and not has_display():
        check_output_file(default_recording_path(name), f"--rerun {RERUN_SPAWN} (no display, saving to)", True)


def checked_env_and_policy(args: argparse.Namespace, name: str, **env_kwargs: Any) -> tuple[Any, Policy]:
    """offroad_sim.evaluation.env_and_policy of the shared flags, after check_run_args (exit 2 with one line on
    bad input)."""
    try:
        check_run_args(args, name)
        return env_and_policy(args.policy, args.terrain, args.friction, **env_kwargs)
    except UsageError as err:
        fail(str(err))


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.evaluate", description=__doc__)
    add_run_arguments(parser, episodes=20)
    parser.add_argument("--json", action="store_true", help="print JSON (summary, episodes), not the table")
    add_rerun_argument(parser, "every episode")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    name = f"evaluate-{args.terrain}"
    env, act = checked_env_and_policy(args, name)
    viewed = view_episodes(env, act, args.episodes, args.seed_offset, rerun=args.rerun, name=name,
                           mesh_cell=args.mesh_cell, progress=not args.no_progress)  # fmt: skip
    data = evaluation.report(viewed.results, args.policy, args.terrain, args.friction, args.seed_offset)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        evaluation.print_report(data)
    if viewed.recording is not None:
        print(f"recording: {viewed.recording} (open with `rerun {viewed.recording}`)", file=sys.stderr)


if __name__ == "__main__":
    main()
