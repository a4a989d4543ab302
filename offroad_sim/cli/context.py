"""Context models of the sources and the similarity weights they give.

    python -m offroad_sim.context fit --source grass [--policy policies/grass] [--out FILE] [--force]
    python -m offroad_sim.context weights [--terrains grass rock] [--frictions 0.2 0.4 ... 1.2] [--json F [--force]]
    python -m offroad_sim.context record --terrain rock [--friction 0.6] [--trials 40] --dataset offroad/rock-v0

`fit` (re)fits a source's transition model on context data from its own terrain
(offroad_sim.sources.export.fit_context). `weights` prints the weights table over target terrains x frictions x
context seeds, like the paper's Tables II and III (offroad_sim.adaptation.weights_table; docs/scale.md).
`record` writes the context trials of `weights` on one target as a Minari dataset for `python -m carol weights
--dataset` (offroad_sim.sources.recording.record_context_dataset; docs/real-robot.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from offroad_sim.adaptation.config import REDUCTIONS, AdaptConfig
from offroad_sim.adaptation.run import DEFAULT_SOURCES
from offroad_sim.adaptation.weights_table import DEFAULT_FRICTIONS, DEFAULT_TERRAINS
from offroad_sim.cli.common import (
    FRICTION,
    add_context_budget_arguments,
    add_sweep_arguments,
    check_context_budget,
    check_preset,
    check_source_folders,
)
from offroad_sim.constants import POLICIES_DIR
from offroad_sim.seeds import MAX_CONTEXT_TRIALS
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


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.context", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    fit = sub.add_parser("fit", help="fit a source's transition model")
    fit.add_argument("--source", required=True, help=f"source terrain preset ({', '.join(PRESETS)})")
    fit.add_argument("--policy", type=Path, default=None, help="source folder (default: policies/<source>)")
    fit.add_argument("--episodes", type=positive_int, default=60, help="context episodes on the source terrain")
    fit.add_argument("--epochs", type=positive_int, default=60, help="training epochs of the transition model")
    fit.add_argument("--seed", type=nonnegative_int, default=0, help="seed of data collection and fitting")
    fit.add_argument("--out", type=Path, default=None, help="transition model file (default: <policy>/transition.pt)")
    fit.add_argument("--force", action="store_true", help="replace an existing --out file")
    w = sub.add_parser("weights", help="print the weights table over target terrains x frictions")
    w.add_argument("--sources", nargs="+", type=Path, default=list(DEFAULT_SOURCES),
                   help="source folders (model.zip + transition.pt)")  # fmt: skip
    w.add_argument("--terrains", nargs="+", default=list(DEFAULT_TERRAINS), help="target terrain presets")
    w.add_argument("--frictions", nargs="+", type=FRICTION, default=list(DEFAULT_FRICTIONS),
                   help=f"target frictions, each in {FRICTION.interval}")  # fmt: skip
    d = AdaptConfig()
    add_context_budget_arguments(w)
    w.add_argument("--temperature", type=positive_float, default=d.temperature, help="softmax temperature of eq. 4")
    w.add_argument("--reduction", choices=REDUCTIONS, default=d.reduction, help="eq. 3 over samples")
    w.add_argument("--seeds", type=nonnegative_int, nargs="+", default=[0], help="context seeds (each: its own trials)")
    w.add_argument("--json", type=Path, default=None, help="also write the table as JSON here")
    w.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    add_sweep_arguments(w, "worker processes, one (terrain, friction, seed) each; progress bars only with 1")
    record = sub.add_parser("record", help="record context trials on one target as a Minari dataset")
    record.add_argument("--terrain", required=True, help=f"target terrain preset ({', '.join(PRESETS)})")
    record.add_argument("--friction", type=FRICTION, default=None,
                        help=f"target friction, in {FRICTION.interval} (default: the preset's range)")  # fmt: skip
    record.add_argument("--trials", type=positive_int, default=d.context_trials, help="context episodes")
    record.add_argument("--seed", type=nonnegative_int, default=0,
                        help="context seed: reset seeds and explorer noise, as `weights --seeds`")  # fmt: skip
    record.add_argument("--dataset", required=True,
                        help="Minari dataset id namespace/name-v0, written under $MINARI_DATASETS_PATH "
                        "(default ~/.minari/datasets)")  # fmt: skip
    record.add_argument("--no-progress", action="store_true", help="disable the progress bar")
    return parser


def run_fit(args: argparse.Namespace) -> None:
    """`fit`, once every check that needs no model has passed (UsageError; creates nothing before)."""
    check_preset(args.source, "source")
    folder = check_input_dir(args.policy or POLICIES_DIR / args.source, "--policy")
    if not (folder / "model.zip").exists():
        raise UsageError(f"no model.zip in {folder}")
    check_input_file(folder / "model.zip", "--policy")
    out = check_output_file(args.out or folder / "transition.pt", "--out", args.force)
    from offroad_sim.sources.export import fit_context

    transition, report, n = fit_context(args.source, None, args.seed, args.episodes, args.epochs)
    transition.save(out)
    print(json.dumps({"transition_model": str(out), "samples": n, "val_mse": report.val_mse,
                      "val_nochange_mse": report.val_nochange_mse}))  # fmt: skip


def run_weights(args: argparse.Namespace) -> None:
    """`weights`, once every check that needs no model has passed (the models' by print_weights_table)."""
    for terrain in args.terrains:
        check_preset(terrain)
    check_source_folders(args.sources)
    check_context_budget(args)
    if len(set(args.seeds)) != len(args.seeds):
        raise UsageError(f"--seeds repeats a seed: {args.seeds}")
    if args.json is not None:
        check_output_file(args.json, "--json", args.force)
    from offroad_sim.adaptation.weights_table import WeightsQuery, print_weights_table

    query = WeightsQuery(tuple(args.sources), tuple(args.terrains), tuple(args.frictions), tuple(args.seeds),
                         (args.trials, args.max_trials, args.width), args.reduction, args.temperature)  # fmt: skip
    table = print_weights_table(query, args.workers, args.backend, args.address)
    if args.json:
        write_json(args.json, table)


def run_record(args: argparse.Namespace) -> None:
    """`record`: the terrain is checked here; the dataset id (well formed, not taken) by record_context_dataset
    before any trial."""
    check_preset(args.terrain)
    if args.trials > MAX_CONTEXT_TRIALS:
        raise UsageError(f"--trials {args.trials}: at most {MAX_CONTEXT_TRIALS} (seeds.context_seeds)")
    from offroad_sim.sources.recording import record_context_dataset

    try:
        dataset = record_context_dataset(args.dataset, args.terrain, args.friction, args.trials, args.seed,
                                         progress=not args.no_progress)  # fmt: skip
    except ValueError as err:
        raise UsageError(f"--dataset {args.dataset!r}: {err}") from None
    print(json.dumps({"dataset": args.dataset, "episodes": dataset.total_episodes, "steps": dataset.total_steps,
                      "path": str(dataset.spec.data_path)}))  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        {"fit": run_fit, "weights": run_weights, "record": run_record}[args.command](args)
    except UsageError as err:
        fail(str(err))


if __name__ == "__main__":
    main()
