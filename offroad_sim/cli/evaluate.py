"""Evaluate any policy on any terrain preset: success rate, |roll|, |pitch| and time to goal.

    python -m offroad_sim.evaluate --policy policies/grass --terrain rock --episodes 50 [--seed-offset K]
        [--friction F] [--json] [--rerun runs/eval.rrd | --rerun spawn] [--force]

Episode i starts from env.reset(seed=seed_offset + i), and policies act deterministically, so a fixed
command prints the same numbers every time. --policy is a source folder holding model.zip (as written by
`train --export`), an SB3 PPO zip, or `scripted` (the pure-pursuit driver without noise). Every argument
is checked before any work starts (bad input: one line `error: ...`, exit code 2); an existing --rerun
file is kept unless --force.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from offroad_sim.cli.common import FRICTION, RERUN_SPAWN, add_rerun_argument, check_rerun_target
from offroad_sim.display import has_display
from offroad_sim.episodes import EpisodeResult, Policy, deterministic_policy, run_episode, summarise
from offroad_sim.viz import MESH_CELL, EpisodeRecorder, default_recording_path, record_episode
from runkit.cli import (
    ArgumentParser,
    check_input_dir,
    check_input_file,
    check_output_file,
    nonnegative_int,
    positive_float,
    positive_int,
)
from runkit.errors import UsageError, fail
from terrains import PRESETS

if TYPE_CHECKING:
    from offroad_sim.env import OffroadNavEnv

SCRIPTED = "scripted"


def add_run_arguments(parser: argparse.ArgumentParser, episodes: int, outputs: str = "--rerun file") -> None:
    """The flags evaluate and view share (`episodes` is the default episode count; `outputs` names what
    --force overwrites)."""
    parser.add_argument(
        "--policy",
        required=True,
        help="a source folder containing model.zip (e.g. policies/grass), an SB3 PPO .zip, "
        f"or '{SCRIPTED}' for the scripted pure-pursuit driver",
    )
    parser.add_argument("--terrain", required=True, help=f"terrain preset: {', '.join(PRESETS)}")
    parser.add_argument("--episodes", type=positive_int, default=episodes, help="number of episodes")
    parser.add_argument(
        "--seed-offset",
        type=nonnegative_int,
        default=0,
        help="episode i uses env.reset(seed=SEED_OFFSET + i)",
    )
    parser.add_argument(
        "--friction",
        type=FRICTION,
        default=None,
        help=f"override the preset's tire-terrain friction, in {FRICTION.interval} (default: the preset's)",
    )
    parser.add_argument(
        "--mesh-cell",
        type=positive_float,
        default=MESH_CELL,
        help="grid spacing of the recorded terrain mesh in metres (0.05 = full heightfield resolution, "
        "about 8 MB per terrain)",
    )
    parser.add_argument("--force", action="store_true", help=f"overwrite an existing {outputs}")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")


def check_run_args(args: argparse.Namespace, name: str) -> None:
    """Raise UsageError (one line, exit 2) on bad shared flags, before any work starts; creates nothing.

    `name` is the recording name (`--rerun spawn` without a display saves to default_recording_path(name))."""
    if args.terrain not in PRESETS:
        raise UsageError(f"unknown terrain {args.terrain!r}; choose one of: {', '.join(PRESETS)}")
    policy_path(args.policy)
    check_rerun_target(args.rerun, args.force)
    if args.rerun == RERUN_SPAWN and not has_display():
        check_output_file(default_recording_path(name), f"--rerun {RERUN_SPAWN} (no display, saving to)", True)


def policy_path(policy: str) -> Path | None:
    """The model zip that `policy` names (None for the scripted driver); UsageError when it is missing."""
    if policy == SCRIPTED:
        return None
    path = Path(policy)
    if path.is_dir():
        check_input_dir(path, "--policy")
        path = path / "model.zip"
    if not path.exists():
        raise UsageError(
            f"cannot read policy {policy}: no such file {path} "
            f"(give a source folder with model.zip, a .zip, or '{SCRIPTED}')"
        )
    check_input_file(path, "--policy")
    if not zipfile.is_zipfile(path):
        raise UsageError(f"cannot read policy {policy}: {path} is not an SB3 zip")
    return path


def load_policy(policy: str, env: OffroadNavEnv) -> Policy:
    """obs -> deterministic action for `policy` (see `policy_path`); UsageError if it cannot drive `env`."""
    path = policy_path(policy)
    if path is None:
        from offroad_sim.driver import ScriptedDriver

        return ScriptedDriver().act
    from stable_baselines3 import PPO

    try:
        model = PPO.load(path, device="cpu")
    except Exception as err:  # SB3 raises many types for a bad zip; report it in one line
        raise UsageError(f"cannot load policy {path}: {type(err).__name__}: {err}".splitlines()[0]) from None
    if (
        model.observation_space.shape != env.observation_space.shape
        or model.action_space.shape != env.action_space.shape
    ):
        raise UsageError(
            f"{path}: policy expects observations {model.observation_space.shape} and actions "
            f"{model.action_space.shape}; OffroadNav has {env.observation_space.shape} and "
            f"{env.action_space.shape}"
        )
    return deterministic_policy(model)


def evaluate(
    env: OffroadNavEnv,
    act: Policy,
    episodes: int,
    seed_offset: int = 0,
    recorder: EpisodeRecorder | None = None,
    progress: bool = True,
) -> list[EpisodeResult]:
    """Run episodes i = 0..episodes-1 from env.reset(seed=seed_offset + i); with an
    offroad_sim.viz.EpisodeRecorder every episode is recorded (labelled 'seed<seed>')."""
    from tqdm import tqdm

    seeds = range(seed_offset, seed_offset + episodes)
    bar = tqdm(seeds, desc="episodes", disable=not progress, file=sys.stderr)
    if recorder is None:
        return [run_episode(env, act, seed) for seed in bar]
    return [record_episode(env, act, seed, recorder) for seed in bar]


def report(args: argparse.Namespace, results: list[EpisodeResult]) -> dict[str, Any]:
    """The JSON-ready summary of a run: its arguments, `episodes.summarise` and every episode."""
    summary = summarise(results)
    summary = {
        key: (None if isinstance(value, float) and math.isnan(value) else value) for key, value in summary.items()
    }
    return {
        "policy": args.policy,
        "terrain": args.terrain,
        "friction": args.friction,
        "seed_offset": args.seed_offset,
        **summary,
        "results": [r.to_dict() for r in results],
    }


def print_table(data: dict[str, Any]) -> None:
    """The summary as a two-column rich table on stdout."""
    from rich.console import Console
    from rich.table import Table

    n, first, results = data["episodes"], data["seed_offset"], data["results"]
    table = Table(title=f"{data['policy']} on {data['terrain']}, {n} episodes (reset seeds {first}..{first + n - 1})")
    table.add_column("metric")
    table.add_column("value")
    frictions = sorted({r["friction"] for r in results})
    low, high = data["success_ci95"]
    rows = {
        "friction": f"{frictions[0]:.2f}" if len(frictions) == 1 else f"{frictions[0]:.2f} to {frictions[-1]:.2f}",
        "success rate": f"{data['success_rate']:.2f} ({sum(r['success'] for r in results)}/{n}), "
        f"95% CI [{low:.2f}, {high:.2f}]",
        "|roll| deg": f"{data['roll_mean']:.2f} +- {data['roll_std']:.2f}",
        "|pitch| deg": f"{data['pitch_mean']:.2f} +- {data['pitch_std']:.2f}",
        "time to goal s": "-" if data["time_mean"] is None else f"{data['time_mean']:.2f} +- {data['time_std']:.2f}",
        "outcomes": ", ".join(f"{k} {v}" for k, v in sorted(data["outcomes"].items())),
    }
    for metric, value in rows.items():
        table.add_row(metric, value)
    Console().print(table)


def checked_env_and_policy(args: argparse.Namespace, name: str, **env_kwargs: Any) -> tuple[OffroadNavEnv, Policy]:
    """The env and the policy the shared flags name (exit 2 with one line on bad input; `name` labels the
    default recording; `env_kwargs` go to OffroadNavEnv, e.g. render_mode)."""
    try:
        check_run_args(args, name)
        from offroad_sim.env import OffroadNavEnv

        env = OffroadNavEnv(terrain=args.terrain, friction=args.friction, **env_kwargs)
        return env, load_policy(args.policy, env)
    except UsageError as err:
        fail(str(err))


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.evaluate", description=__doc__)
    add_run_arguments(parser, episodes=20)
    parser.add_argument(
        "--json",
        action="store_true",
        help="print a JSON dict (summary and per-episode results) instead of the table",
    )
    add_rerun_argument(parser, "every episode")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    env, act = checked_env_and_policy(args, f"evaluate-{args.terrain}")
    recorder = EpisodeRecorder(args.rerun, f"evaluate-{args.terrain}", args.mesh_cell) if args.rerun else None
    with recorder or contextlib.nullcontext():
        results = evaluate(env, act, args.episodes, args.seed_offset, recorder, progress=not args.no_progress)
    data = report(args, results)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print_table(data)
    if recorder is not None and recorder.path is not None:
        print(f"recording: {recorder.path} (open with `rerun {recorder.path}`)", file=sys.stderr)


if __name__ == "__main__":
    main()
