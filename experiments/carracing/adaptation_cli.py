"""The adaptation study's subcommands of ``python -m experiments.carracing``: ``compare`` (run the pending
(target, method, seed) runs, SK, the report) and ``curves`` (the report again from the finished runs).

Every argument is checked before any work: numbers, targets and methods at parse time, the sources and the
output folder's finished runs before the first run starts; bad input is one line ``error: ...``, exit code 2.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

from experiments.carracing.adaptation import METHODS
from experiments.carracing.settings import DEFAULT_SOURCES
from runkit.cli import check_input_dir, check_output_dir, nonnegative_int
from runkit.errors import UsageError
from runkit.runs import prepare_output_dir

DEFAULT_OUT = Path("benchmarks/results/carracing/adaptation")
#: The targets of the study by default: mu = 0.2, 0.7, 1.3, 2.3 (none of them a source's friction).
DEFAULT_TARGETS = ("a", "c", "e", "h")
METHOD_NAMES = tuple(METHODS)
DEFAULT_SEEDS = (0, 1, 2, 3, 4)


def settings_from(args: argparse.Namespace) -> Any:
    """The AdaptationSettings of a compare command line (UsageError for a budget that is not whole rollouts)."""
    from experiments.carracing.adaptation import AdaptationSettings

    given = {k: getattr(args, k) for k in ("timesteps", "eval_every", "eval_episodes") if getattr(args, k) is not None}
    try:
        return replace(AdaptationSettings(), **given)
    except ValueError as err:  # "FIELD must ...": the message names the flag instead
        field, rest = str(err).split(" ", 1)
        raise UsageError(f"--{field.replace('_', '-')} {rest}") from None


def _check_compare(args: argparse.Namespace) -> None:
    """Parse-time checks of compare that concern several flags: the budget, duplicate entries."""
    settings_from(args)
    for flag, values in (("--targets", args.targets or []), ("--methods", args.methods), ("--seeds", args.seeds)):
        if len(set(values)) < len(values):
            raise UsageError(f"{flag} lists an entry twice: {' '.join(map(str, values))}")


def run_compare(args: argparse.Namespace) -> int:
    """The adaptation study: pending runs (finished ones skipped, --force starts over), SK, the report."""
    from experiments.carracing import adaptation, adaptation_report

    settings = settings_from(args)
    check_input_dir(args.sources, "--sources")
    adaptation.source_folders(args.sources)
    check_output_dir(args.out, "--out", force=True)  # an existing study is resumed
    targets = args.targets or list(DEFAULT_TARGETS)
    specs = [adaptation.RunSpec(t, m, s) for s in args.seeds for t in targets for m in args.methods]
    if args.force:
        prepare_output_dir(args.out, force=True)
    else:
        adaptation.check_study(specs, settings, args.sources, args.out)
    args.out.mkdir(parents=True, exist_ok=True)
    adaptation_report.run_study(targets, args.methods, args.seeds, settings, args.sources, args.out, args.jobs)
    return 0


def run_curves(args: argparse.Namespace) -> int:
    """The report (summary.json, curves.png) from the finished runs in --out."""
    check_input_dir(args.out, "--out")
    from experiments.carracing.adaptation_report import write_report

    write_report(args.out)
    return 0


def quick_compare(sources: Path, out: Path, jobs: int, force: bool) -> None:
    """A smoke test of the study into ``out``: every method on target c, seed 0, two rollouts of 2 x 64 env
    steps, 200-step episodes (numbers meaningless); --force empties ``out`` first."""
    from experiments.carracing import adaptation, adaptation_report
    from experiments.carracing.settings import SOURCE_PPO

    settings = adaptation.AdaptationSettings(timesteps=256, eval_every=128, eval_episodes=1, final_eval_episodes=2,
                                             context_steps=500, n_envs=2, episode_steps=200,
                                             ppo=replace(SOURCE_PPO, n_steps=64, batch_size=64))  # fmt: skip
    if force:
        prepare_output_dir(out, force=True)
    adaptation_report.run_study(["c"], list(adaptation.METHODS), [0], settings, sources, out, jobs)


def add_commands(sub: Any) -> None:
    """Add ``compare`` and ``curves`` to the subcommands ``sub`` of ``python -m experiments.carracing``."""
    from experiments import cli
    from experiments.carracing.adaptation import AdaptationSettings
    from experiments.carracing.tasks import target_argument

    defaults = AdaptationSettings()
    cmp = sub.add_parser("compare", help="the adaptation study: CARoL, CARoL+, PD, LfS runs and SK, with the report")
    cli.add_targets(cmp, target_argument, "targets a..h or frictions > 0; default a c e h (mu 0.2 0.7 1.3 2.3)")
    cmp.add_argument("--methods", nargs="+", choices=METHOD_NAMES, default=list(METHOD_NAMES), help="methods")
    cmp.add_argument("--seeds", nargs="+", type=nonnegative_int, default=list(DEFAULT_SEEDS), help="run seeds")
    cli.add_count(cmp, "--timesteps", None, f"env steps per run, whole rollouts of {defaults.rollout} "
                  f"(default: {defaults.timesteps})")  # fmt: skip
    cli.add_count(cmp, "--eval-every", None, "env steps between curve evaluations, whole rollouts "
                  f"(default: {defaults.eval_every})")  # fmt: skip
    cli.add_count(cmp, "--eval-episodes", None, f"episodes per curve evaluation (default: {defaults.eval_episodes})")
    cli.add_jobs(cmp, "runs")
    cli.add_folder(cmp, "--sources", DEFAULT_SOURCES, "root of the sources (SOURCES/T1..T3)")
    cli.add_folder(cmp, "--out", DEFAULT_OUT, "study folder (an existing one is resumed)")
    cli.add_switch(cmp, "--force", "empty --out first and run every run again")
    cmp.add_check(_check_compare)
    cmp.set_defaults(run=run_compare)

    crv = sub.add_parser("curves", help="the adaptation report (summary.json, curves.png) from finished runs")
    cli.add_folder(crv, "--out", DEFAULT_OUT, "study folder")
    crv.set_defaults(run=run_curves)
