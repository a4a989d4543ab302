"""The off-road benchmark where context decides: premise, context study, held-out adaptation, report.

    python -m offroad_sim.benchmark premise [--episodes 200]           # each source on every preset
    python -m offroad_sim.benchmark context [--seeds 0 ... 9]          # weights vs friction on rock
    python -m offroad_sim.benchmark run [--targets rock-field ...]     # CARoL and the baselines, resumable
    python -m offroad_sim.benchmark report [--markdown F] [--json F]   # seed-level bootstrap CIs, claims
                                           [--targets ...] [--seeds ...]   # other pipeline seeds than each target's

Every unit of work (one source on one preset, one context seed on one target, one pipeline seed's unit on
one target) writes its own JSON file under --out (default runs/benchmark) when it ends, atomically; running
a command again skips the finished units, so a stopped sweep continues where it stopped. Units run in
--workers processes (default: one per core). Targets (offroad_sim.adaptation.protocol): rock-field (the
paper's friction U[0.57, 0.73], 10 pipeline seeds), rock-0.45 and rock-0.85 (5 each). From Python:
offroad_sim.adaptation.benchmark (premise, context_study, run_protocol, report).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from offroad_sim.adaptation.benchmark import CONTEXT_FRICTIONS, check_sources_record
from offroad_sim.adaptation.run import DEFAULT_SOURCES
from offroad_sim.cli.common import (
    FRICTION,
    add_context_budget_arguments,
    add_sweep_arguments,
    check_context_budget,
    check_source_folders,
)
from runkit.cli import ArgumentParser, check_output_file, nonnegative_int, positive_int
from runkit.errors import UsageError, fail
from runkit.runs import write_json


def build_parser() -> argparse.ArgumentParser:
    from offroad_sim.adaptation.protocol import TARGETS

    parser = ArgumentParser(prog="python -m offroad_sim.benchmark", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    commands = {
        "premise": "each source on every preset: success, |roll| + |pitch| with 95%% CIs",
        "context": "similarity weights on rock at fixed frictions and on the field, over context seeds",
        "run": "the adaptation protocol on the rock targets (resumable)",
        "report": "tables with seed-level bootstrap CIs and the claims C3, C4",
    }
    subs = {name: sub.add_parser(name, help=text, description=text) for name, text in commands.items()}
    for p in subs.values():
        p.add_argument("--out", type=Path, default=Path("runs/benchmark"), help="benchmark folder")
        p.add_argument(
            "--sources", nargs="+", type=Path, default=list(DEFAULT_SOURCES), help="source folders"
        )
    for name in ("premise", "context", "run"):
        add_sweep_arguments(subs[name], "worker processes")
    subs["premise"].add_argument("--episodes", type=positive_int, default=200, help="episodes per source and preset")
    subs["context"].add_argument(
        "--frictions", nargs="+", type=FRICTION, default=list(CONTEXT_FRICTIONS), help="fixed rock frictions"
    )
    subs["context"].add_argument(
        "--seeds", nargs="+", type=nonnegative_int, default=list(range(10)), help="context seeds"
    )
    add_context_budget_arguments(subs["context"])
    for name in ("run", "report"):
        subs[name].add_argument("--targets", nargs="+", choices=TARGETS, default=list(TARGETS), help="targets")
        subs[name].add_argument(
            "--seeds", nargs="+", type=nonnegative_int, default=None, help="pipeline seeds (default: each target's)"
        )
    subs["report"].add_argument("--markdown", type=Path, default=None, help="also write the report here")
    subs["report"].add_argument("--json", type=Path, default=None, help="also write the numbers here")
    subs["report"].add_argument("--force", action="store_true", help="overwrite existing --markdown/--json files")
    return parser


def run_command(args: argparse.Namespace) -> None:
    """The work of `args.command`, with the output files of `report` checked before any work."""
    from offroad_sim.adaptation import benchmark

    sweep: dict[str, Any] = {"workers": getattr(args, "workers", 1), "backend": getattr(args, "backend", "local"),
             "address": getattr(args, "address", None)}  # fmt: skip
    if args.command == "premise":
        print(benchmark.premise(args.out, args.sources, args.episodes, **sweep))
    elif args.command == "context":
        budget = (args.trials, args.max_trials, args.width)
        print(benchmark.context_study(args.out, args.sources, args.frictions, args.seeds, budget, **sweep))
    elif args.command == "run":
        benchmark.run_protocol(args.out, args.sources, args.targets, args.seeds, **sweep)
    else:
        for flag, path in (("--markdown", args.markdown), ("--json", args.json)):
            if path is not None:
                check_output_file(path, flag, args.force)
        text, numbers = benchmark.report(args.out, args.sources, args.targets, args.seeds)
        print(text)
        if args.markdown is not None:
            args.markdown.write_text(text + "\n")
        if args.json is not None:
            write_json(args.json, numbers)


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        check_source_folders(args.sources)
        if args.command == "context":
            check_context_budget(args)
        check_sources_record(args.out, args.sources, write=args.command != "report")
        run_command(args)
    except UsageError as err:
        fail(str(err))


if __name__ == "__main__":
    main()
