"""Context models of the sources and the similarity weights they give.

    python -m offroad_sim.context fit --source grass [--policy policies/grass] [--force]
    python -m offroad_sim.context weights [--terrains grass rock] [--frictions 0.2 0.4 ... 1.2] [--json F [--force]]

`fit` (re)fits a source's transition model on data from its own terrain (the trained policy plus noise
and the noisy scripted driver) and writes transition.pt into the source folder (refusing to replace an
existing one without --force). `weights` prints the weights table over a sweep of target terrains and
frictions, like the paper's Tables II and III; each target's context comes from `--trials` scripted
episodes with noise. Every argument (numbers, paths, the sources' policies and transition models against
the env's observation and action sizes) is checked before any work starts: bad input prints one line
`error: ...` and exits with code 2; an existing --json file is kept unless --force.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from offroad_sim.constants import POLICIES_DIR
from offroad_sim.runinfo import FRICTION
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
    weights.add_argument("--trials", type=positive_int, default=20, help="scripted context episodes per target")
    weights.add_argument("--temperature", type=positive_float, default=0.1, help="softmax temperature of eq. 4")
    weights.add_argument("--reduction", choices=("mean", "sum"), default="mean", help="eq. 3 over samples")
    weights.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the context episodes")
    weights.add_argument("--json", type=Path, default=None, help="also write the table as JSON here")
    weights.add_argument("--force", action="store_true", help="overwrite an existing --json file")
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
    for folder in args.sources:
        check_input_dir(folder, "--sources")
        for name in ("model.zip", "transition.pt"):
            if not (folder / name).exists():
                raise UsageError(f"--sources {folder}: no {name} (a source folder holds model.zip and transition.pt)")
            check_input_file(folder / name, "--sources")
    if args.json is not None:
        check_output_file(args.json, "--json", args.force)


def load_checked_sources(paths: list):
    """Load the sources (folders, or (model.zip, transition.pt or None) pairs: see carol.load_source) and
    check their policies and transition models against the env's spaces (UsageError naming the file)."""
    from carol import SourceLoadError, SpaceMismatchError, TransitionModelLoadError, check_sources, load_source
    from offroad_sim.env import OffroadNavEnv

    try:
        sources = [load_source(p) for p in paths]
        env = OffroadNavEnv(terrain="grass")
        check_sources(sources, env.observation_space, env.action_space)
    except (FileNotFoundError, SourceLoadError, SpaceMismatchError, TransitionModelLoadError) as err:
        raise UsageError(str(err)) from None
    return sources


def run_fit(args: argparse.Namespace) -> None:
    folder = check_fit_args(args)
    from offroad_sim.export import fit_context

    source = load_checked_sources([(folder / "model.zip", None)])[0]  # the old transition.pt is replaced
    transition, report, n = fit_context(source.model, args.source, None, args.seed, args.episodes, args.epochs)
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


def run_weights(args: argparse.Namespace) -> None:
    check_weights_args(args)
    from carol import prediction_errors, similarity_weights
    from offroad_sim.adaptation import CONTEXT_SEEDS
    from offroad_sim.context_data import collect_episodes
    from offroad_sim.driver import ScriptedDriver
    from offroad_sim.env import OffroadNavEnv

    sources = load_checked_sources(args.sources)
    dims = {tuple(s.transition_model.target_dims) for s in sources}
    if len(dims) != 1:
        raise UsageError(f"the sources' transition models predict different state dims: {sorted(dims)}")
    names = [s.name for s in sources]
    rows = []
    print("| target | friction | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for terrain in args.terrains:
        for friction in args.frictions:
            env = OffroadNavEnv(terrain=terrain, friction=friction)
            seeds = [CONTEXT_SEEDS + 1000 * args.seed + i for i in range(args.trials)]
            data, _ = collect_episodes(
                env, ScriptedDriver(noise_std=0.3, seed=args.seed).act, seeds, f"{terrain} {friction}"
            )
            errors = prediction_errors([s.transition_model for s in sources], data, reduction=args.reduction)
            weights = similarity_weights(errors, args.temperature)
            rows.append(
                {"terrain": terrain, "friction": friction, "errors": errors.tolist(), "weights": weights.tolist()}
            )
            print(f"| {terrain} | {friction:.2f} | " + " | ".join(f"{w:.2f}" for w in weights) + " |")
    if args.json:
        write_json(
            args.json,
            {
                "sources": names,
                "temperature": args.temperature,
                "reduction": args.reduction,
                "trials": args.trials,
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
