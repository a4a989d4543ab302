"""Context models of the sources and the similarity weights they give.

    python -m offroad_sim.context fit --source grass [--policy policies/grass] [--force]
    python -m offroad_sim.context weights [--terrains grass rock] [--frictions 0.2 0.4 ... 1.2]

`fit` (re)fits a source's transition model on data from its own terrain (the trained policy plus noise
and the noisy scripted driver) and writes transition.pt into the source folder (refusing to replace an
existing one without --force). `weights` prints the weights table over a sweep of target terrains and
frictions, like the paper's Tables II and III; each target's context comes from `--trials` scripted
episodes with noise.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from offroad_sim.constants import POLICIES_DIR
from offroad_sim.runinfo import UsageError, fail, write_json
from terrains import PRESETS

DEFAULT_FRICTIONS = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m offroad_sim.context", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    fit = sub.add_parser("fit", help="fit a source's transition model")
    fit.add_argument("--source", required=True, help=f"source terrain preset ({', '.join(PRESETS)})")
    fit.add_argument("--policy", type=Path, default=None, help="source folder (default policies/<source>)")
    fit.add_argument("--episodes", type=int, default=60, help="context episodes on the source terrain")
    fit.add_argument("--epochs", type=int, default=60, help="training epochs of the transition model")
    fit.add_argument("--seed", type=int, default=0, help="seed of data collection and fitting")
    fit.add_argument("--force", action="store_true", help="replace an existing transition.pt")
    weights = sub.add_parser("weights", help="print the weights table over target terrains x frictions")
    weights.add_argument(
        "--sources",
        nargs="+",
        type=Path,
        default=[POLICIES_DIR / "concrete", POLICIES_DIR / "grass"],
        help="source folders",
    )
    weights.add_argument("--terrains", nargs="+", default=["grass", "rock"], help="target terrain presets")
    weights.add_argument(
        "--frictions", nargs="+", type=float, default=list(DEFAULT_FRICTIONS), help="target frictions, each in (0, 2]"
    )
    weights.add_argument("--trials", type=int, default=20, help="scripted context episodes per target")
    weights.add_argument("--temperature", type=float, default=0.1, help="softmax temperature of eq. 4")
    weights.add_argument("--reduction", choices=("mean", "sum"), default="mean", help="eq. 3 over samples")
    weights.add_argument("--seed", type=int, default=0, help="seed of the context episodes")
    weights.add_argument("--json", type=Path, default=None, help="also write the table as JSON here")
    return parser


def run_fit(args: argparse.Namespace) -> None:
    from carol import load_source
    from offroad_sim.export import fit_context

    folder = args.policy or POLICIES_DIR / args.source
    if args.source not in PRESETS:
        raise UsageError(f"unknown source {args.source!r}; choose one of: {', '.join(PRESETS)}")
    if not (folder / "model.zip").is_file():
        raise UsageError(f"no model.zip in {folder}")
    if (folder / "transition.pt").exists() and not args.force:
        raise UsageError(f"{folder / 'transition.pt'} exists; pass --force to replace it")
    if args.episodes <= 0 or args.epochs <= 0:
        raise UsageError("--episodes and --epochs must be positive")
    source = load_source(folder)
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
    from carol import prediction_errors, similarity_weights
    from offroad_sim.adapt import load_sources
    from offroad_sim.adaptation import CONTEXT_SEEDS
    from offroad_sim.context_data import collect_episodes
    from offroad_sim.driver import ScriptedDriver
    from offroad_sim.env import OffroadNavEnv

    for terrain in args.terrains:
        if terrain not in PRESETS:
            raise UsageError(f"unknown terrain {terrain!r}; choose one of: {', '.join(PRESETS)}")
    if any(not 0 < f <= 2 for f in args.frictions) or args.trials <= 0 or args.temperature <= 0:
        raise UsageError("frictions must lie in (0, 2]; --trials and --temperature must be positive")
    sources = load_sources(args.sources)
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
