"""Context models of the sources and the similarity weights they give.

    python -m offroad_sim.context fit --source grass [--policy policies/grass] [--force]
    python -m offroad_sim.context weights [--terrains grass rock] [--frictions 0.2 0.4 ... 1.2] [--json F [--force]]

`fit` (re)fits a source's transition model on data from its own terrain (driven by the context explorer,
offroad_sim.driver.ManoeuvreDriver) and writes transition.pt into the source folder (refusing to replace an
existing one without --force). `weights` prints the weights table over a sweep of target terrains and
frictions, like the paper's Tables II and III; each target's context comes from `--trials` episodes of the
same explorer, once per context seed in `--seeds`. Each (terrain, friction, seed) is one task of runkit.sweep
(docs/scale.md), in --workers processes or as Ray tasks with --backend ray; every task is seeded by its own
arguments alone, so the table does not depend on where or in which order they ran. Every argument (numbers,
paths, the sources' policies and transition models against the env's observation and action sizes) is checked
before any work starts: bad input prints one line `error: ...` and exits with code 2; an existing --json file
is kept unless --force.
"""

from __future__ import annotations

import argparse
import functools
import json
from pathlib import Path
from typing import Any

from offroad_sim.adaptation.config import REDUCTIONS, AdaptConfig
from offroad_sim.cli.common import (
    FRICTION,
    ContextBudget,
    add_context_budget_arguments,
    add_sweep_arguments,
    check_context_budget,
    check_source_folders,
)
from offroad_sim.constants import POLICIES_DIR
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
from runkit.runs import write_json
from terrains import PRESETS

DEFAULT_FRICTIONS = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.context", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    fit = sub.add_parser("fit", help="fit a source's transition model")
    fit.add_argument("--source", required=True, help=f"source terrain preset ({', '.join(PRESETS)})")
    fit.add_argument("--policy", type=Path, default=None, help="source folder (default: policies/<source>)")
    fit.add_argument("--episodes", type=positive_int, default=60, help="context episodes on the source terrain")
    fit.add_argument("--epochs", type=positive_int, default=60, help="training epochs of the transition model")
    fit.add_argument("--seed", type=nonnegative_int, default=0, help="seed of data collection and fitting")
    fit.add_argument("--force", action="store_true", help="replace an existing transition.pt")
    weights = sub.add_parser("weights", help="print the weights table over target terrains x frictions")
    weights.add_argument(
        "--sources",
        nargs="+",
        type=Path,
        default=[POLICIES_DIR / "concrete", POLICIES_DIR / "grass"],
        help="source folders (model.zip + transition.pt) (default: the shipped concrete and grass)",
    )
    weights.add_argument("--terrains", nargs="+", default=["grass", "rock"], help="target terrain presets")
    weights.add_argument(
        "--frictions",
        nargs="+",
        type=FRICTION,
        default=list(DEFAULT_FRICTIONS),
        help=f"target frictions, each in {FRICTION.interval}",
    )
    d = AdaptConfig()
    add_context_budget_arguments(weights)
    weights.add_argument(
        "--temperature", type=positive_float, default=d.temperature, help="softmax temperature of eq. 4"
    )
    weights.add_argument("--reduction", choices=REDUCTIONS, default=d.reduction, help="eq. 3 over samples")
    weights.add_argument(
        "--seeds", type=nonnegative_int, nargs="+", default=[0], help="context seeds (each: its own trials)"
    )
    weights.add_argument("--json", type=Path, default=None, help="also write the table as JSON here")
    weights.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    add_sweep_arguments(weights, "worker processes, one (terrain, friction, seed) each; progress bars only with 1")
    return parser


def check_fit_args(args: argparse.Namespace) -> Path:
    """The source folder of `fit`, after every check that needs no model (UsageError; creates nothing)."""
    if args.source not in PRESETS:
        raise UsageError(f"unknown source {args.source!r}; choose one of: {', '.join(PRESETS)}")
    folder = check_input_dir(args.policy or POLICIES_DIR / args.source, "--policy")
    if not (folder / "model.zip").exists():
        raise UsageError(f"no model.zip in {folder}")
    check_input_file(folder / "model.zip", "--policy")
    if (folder / "transition.pt").exists() and not args.force:
        raise UsageError(f"{folder / 'transition.pt'} exists; pass --force to replace it")
    check_output_file(folder / "transition.pt", "--policy", force=True)
    return folder


def check_weights_args(args: argparse.Namespace) -> None:
    """Every check of `weights` that needs no model (UsageError; creates nothing)."""
    for terrain in args.terrains:
        if terrain not in PRESETS:
            raise UsageError(f"unknown terrain {terrain!r}; choose one of: {', '.join(PRESETS)}")
    check_source_folders(args.sources)
    check_context_budget(args)
    if args.json is not None:
        check_output_file(args.json, "--json", args.force)


def run_fit(args: argparse.Namespace) -> None:
    folder = check_fit_args(args)
    from offroad_sim.sources.export import fit_context

    transition, report, n = fit_context(args.source, None, args.seed, args.episodes, args.epochs)
    transition.save(folder / "transition.pt")
    print(
        json.dumps(
            {
                "source": str(folder),
                "samples": n,
                "val_mse": report.val_mse,
                "val_nochange_mse": report.val_nochange_mse,
            }
        )
    )


@functools.cache
def _sources(folders: tuple[Path, ...]) -> list[Any]:
    """The loaded sources of `folders`, once per process (the tasks only read them)."""
    from offroad_sim.sources.loading import load_sources

    return load_sources(list(folders))


def weights_row(task: tuple[tuple[Path, ...], str, float, int, ContextBudget, str, float, bool]) -> dict[str, Any]:
    """A runkit.sweep task: the context weights of one target (terrain, friction) from context seed `seed`'s
    episodes of the context explorer under the budget (first batch, cap, width); the table row as a dict."""
    folders, terrain, friction, seed, (trials, max_trials, width), reduction, temperature, progress = task
    import torch

    from offroad_sim.adaptation.context import measure_context
    from offroad_sim.sources.context_data import context_explorer

    torch.set_num_threads(1)
    found = measure_context(
        _sources(folders), terrain, friction, context_explorer(seed), trials, seed, max_trials=max_trials,
        width=width, reduction=reduction, temperature=temperature, desc=f"{terrain} {friction} seed {seed}",
        progress=progress,
    )  # fmt: skip
    return {"terrain": terrain, "friction": friction, "seed": seed, **found.to_dict()}


def run_weights(args: argparse.Namespace) -> None:
    check_weights_args(args)
    if len(set(args.seeds)) != len(args.seeds):
        raise UsageError(f"--seeds repeats a seed: {args.seeds}")
    from runkit.sweep import run_tasks

    folders = tuple(args.sources)
    names = [s.name for s in _sources(folders)]
    progress = args.workers == 1 and args.backend == "local"
    budget = (args.trials, args.max_trials, args.width)
    tasks = [(folders, terrain, friction, seed, budget, args.reduction, args.temperature, progress)
             for terrain in args.terrains for friction in args.frictions for seed in args.seeds]  # fmt: skip
    print("| target | friction | seed | trials | " + " | ".join(f"w {n}" for n in names) + " | 90% width |")
    print("|---|---|---|---|" + "---|" * len(names) + "---|")
    finished: dict[int, dict[str, Any]] = {}
    shown = 0

    def print_in_order(index: int, row: dict[str, Any]) -> None:
        """Print each row once it and every row before it are done: the table keeps the order of `tasks`."""
        nonlocal shown
        finished[index] = row
        while shown in finished:
            row = finished.pop(shown)
            print(f"| {row['terrain']} | {row['friction']:.2f} | {row['seed']} | {row['trials']} | "
                  + " | ".join(f"{w:.3f}" for w in row["weights"]) + f" | {row['width']:.3f} |",
                  flush=True)  # fmt: skip
            shown += 1

    rows = run_tasks(weights_row, tasks, args.workers, print_in_order, args.backend, args.address)
    if args.json:
        write_json(
            args.json,
            {
                "sources": names,
                "temperature": args.temperature,
                "reduction": args.reduction,
                "trials": args.trials,
                "max_trials": args.max_trials,
                "width": args.width,
                "explorer": "manoeuvres",
                "rows": rows,
            },
        )


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        run_fit(args) if args.command == "fit" else run_weights(args)
    except UsageError as err:
        fail(str(err))


if __name__ == "__main__":
    main()
