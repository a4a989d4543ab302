"""The changing-ground benchmark: online, quality-aware and whole-strategy CARoL on ground that changes.

    python -m offroad_sim.online run [--targets ...] [--methods ...] [--seeds ...]   # resumable units
    python -m offroad_sim.online summary [--plot PNG]                              # <out>/summary.json
    python -m offroad_sim.online eta [--seeds ...]                                 # eta on training targets

`run` computes the units (target, method, pipeline seed) with no file yet under --out, each written atomically
as <target>/parts/seed<s>/<method>.json when it ends, then writes <out>/summary.json (flat rows, paired
Student-t claims with verdicts). Targets: ridge-concrete-grass, ridge-grass-concrete, ridge-patches,
rock-patches (friction changes along the route) and rock (the stationary field). Methods: CARoL (weights
measured once, Algorithm 1), CARoL online (mixture under streaming weights), CARoL quality (quality-aware
weights, Algorithm 1), CARoL whole (one source per episode by weight), oracle switcher, PD, SK concrete, SK
grass. A folder keeps the settings it was started with (<out>/config.json). See docs/results/online.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from offroad_sim.online.protocol import METHODS, PIPELINE_SEEDS, TARGETS, OnlineConfig
from offroad_sim.seeds import MAX_CONTEXT_TRIALS, PIPELINE_STRIDE
from runkit.cli import (
    ArgumentParser,
    check_output_file,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
)
from runkit.errors import UsageError, fail
from runkit.runs import check_unpacked

RESULTS = Path("benchmarks/results/online")
"""The default benchmark folder."""
DEFAULTS = OnlineConfig()


def _budget_arguments(parser: ArgumentParser) -> None:
    """The OnlineConfig flags."""
    add = parser.add_argument
    add("--episodes", type=positive_int, default=DEFAULTS.eval_episodes, help="evaluation episodes per unit")
    add(
        "--context-trials",
        type=positive_int,
        default=DEFAULTS.context_trials,
        help="context trials (weights at the start)",
    )
    add("--iterations", type=positive_int, default=DEFAULTS.iterations, help="Algorithm 1 iterations")
    add("--episodes-per-iteration", type=positive_int, default=DEFAULTS.episodes_per_iteration,
        help="on-policy episodes per iteration")  # fmt: skip
    add("--quality-episodes", type=positive_int, default=DEFAULTS.quality_episodes,
        help="quality trials per source (CARoL quality's extra target episodes: 2 x this)")  # fmt: skip
    add("--temperature", type=positive_float, default=DEFAULTS.temperature, help="eq. 4 temperature")
    add("--half-life", type=positive_float, default=DEFAULTS.half_life, help="online weights' half-life, steps")
    add("--trace-episodes", type=nonnegative_int, default=DEFAULTS.trace_episodes,
        help="episodes per online unit whose weight trace is kept")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.online", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="the units not yet computed, cheapest method first (resumable)")
    summary = sub.add_parser("summary", help="<out>/summary.json (and the weight-trace plot)")
    eta = sub.add_parser("eta", help="choose CARoL quality's eta on the training targets (<out>/eta.json)")
    for p in (run, summary, eta):
        p.add_argument("--out", type=Path, default=RESULTS, help="benchmark folder")
    for p in (run, eta):
        _budget_arguments(p)
    run.add_argument("--targets", nargs="+", choices=list(TARGETS), default=list(TARGETS), help="targets")
    run.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(METHODS), help="methods")
    run.add_argument("--seeds", nargs="+", type=nonnegative_int, default=list(PIPELINE_SEEDS), help="pipeline seeds")
    run.add_argument("--eta", type=nonnegative_float, default=None,
                     help="CARoL quality's eta (default: <out>/eta.json, from the eta command)")  # fmt: skip
    run.add_argument("--workers", type=positive_int, default=1, help="worker processes")
    eta.add_argument("--seeds", nargs="+", type=nonnegative_int, default=[0, 1, 2], help="seeds per training target")
    eta.add_argument("--sk-episodes", type=positive_int, default=50, help="episodes per source's success there")
    summary.add_argument("--plot", type=Path, default=None, help="also write the weight-trace PNG here")
    summary.add_argument("--force", action="store_true", help="overwrite an existing --plot file")
    return parser


def config(args: argparse.Namespace) -> OnlineConfig:
    """The OnlineConfig of `args`."""
    return OnlineConfig(eval_episodes=args.episodes, context_trials=args.context_trials, iterations=args.iterations,
                        episodes_per_iteration=args.episodes_per_iteration, quality_episodes=args.quality_episodes,
                        eta=getattr(args, "eta", None), temperature=args.temperature, half_life=args.half_life,
                        trace_episodes=args.trace_episodes)  # fmt: skip


def run_command(args: argparse.Namespace) -> None:
    """The work of `args.command`."""
    from offroad_sim.online.summary import plot_traces, write_summary

    if args.command == "run":
        from offroad_sim.online.protocol import plan
        from offroad_sim.online.runner import run_plan

        started = time.perf_counter()

        def done(unit) -> None:
            print(f"done {unit[0]} {unit[1]} seed{unit[2]} ({time.perf_counter() - started:.0f} s)", flush=True)

        units = plan(args.targets, args.methods, args.seeds)
        count = run_plan(args.out, config(args), units, args.workers, done)
        print(f"{count} units computed; summary: {write_summary(args.out)}")
    elif args.command == "summary":
        if args.plot is not None:
            check_output_file(args.plot, "--plot", args.force)
        print(write_summary(args.out))
        if args.plot is not None:
            try:
                print(plot_traces(args.out, args.plot))
            except FileNotFoundError as err:
                raise UsageError(f"--plot: no CARoL online traces yet ({err.filename})") from None
    else:
        from offroad_sim.online.eta import choose

        print(choose(args.out, config(args), args.seeds, args.sk_episodes))


def check_budget(args: argparse.Namespace) -> None:
    """UsageError when a phase asks for more episodes than one pipeline seed's reset seeds hold."""
    limits = {"episodes": PIPELINE_STRIDE, "quality_episodes": PIPELINE_STRIDE, "context_trials": MAX_CONTEXT_TRIALS}
    for name, limit in limits.items():
        if getattr(args, name, 0) > limit:
            raise UsageError(f"--{name.replace('_', '-')} {getattr(args, name)}: at most {limit} (offroad_sim.seeds)")


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        check_budget(args)
        check_unpacked(args.out)
        run_command(args)
    except UsageError as err:
        fail(str(err))


if __name__ == "__main__":
    main()
