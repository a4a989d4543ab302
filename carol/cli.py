"""carol's command line: the similarity weights of sources on recorded context data, no simulator needed.

    python -m carol weights --sources DIR... --dataset NAME|FILE.npz [--json FILE [--force]]

`weights` loads the sources (folders of model.zip + transition.pt, see carol.load_source), reads the dataset (a
local Minari dataset id, looked up under $MINARI_DATASETS_PATH, or a plain .npz: see carol.datasets), checks it
against the sources' observation and action spaces, and prints each source's eq. 3 error, eq. 4 weight and
its bootstrap interval over the dataset's episodes, with the data report (carol.data_report: transitions,
episodes, the share outside each model's training inputs, and a warning when the weights extrapolate). Bad
input prints one line `error: ...` and exits with code 2, writing nothing; an existing --json is kept unless
--force.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym

from carol.data_report import WeightsReport, data_report
from carol.datasets import MIN_TRANSITIONS, ContextData, DatasetError, check_context_data, load_context_data
from carol.knowledge import Source, SourceLoadError, SpaceMismatchError, check_sources, load_source
from carol.similarity import DEFAULT_TEMPERATURE, REDUCTIONS, prediction_errors, similarity_weights, weight_interval
from carol.transition import TransitionModel, TransitionModelLoadError
from runkit.cli import ArgumentParser, check_output_file, nonnegative_int, positive_float, positive_int
from runkit.errors import UsageError, fail
from runkit.runs import write_json

__all__ = ["build_parser", "compute_weights", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``python -m carol``."""
    parser = ArgumentParser(prog="python -m carol", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    w = sub.add_parser("weights", help="similarity weights of sources on a recorded context dataset")
    w.add_argument("--sources", nargs="+", type=Path, required=True, help="source folders (model.zip + transition.pt)")
    w.add_argument("--dataset", required=True, help="a local Minari dataset id (namespace/name-v0) or a .npz file")
    w.add_argument("--reduction", choices=REDUCTIONS, default="huber", help="eq. 3 over samples")
    w.add_argument("--temperature", type=positive_float, default=DEFAULT_TEMPERATURE, help="eq. 4's temperature")
    w.add_argument("--level", type=positive_float, default=0.9, help="level of the bootstrap interval, in (0, 1)")
    w.add_argument("--resamples", type=positive_int, default=200, help="bootstrap resamples of the episodes")
    w.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the bootstrap")
    w.add_argument("--min-transitions", type=positive_int, default=MIN_TRANSITIONS, help="fewest transitions accepted")
    w.add_argument("--json", type=Path, default=None, help="also write the weights and data report as JSON here")
    w.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    return parser


def load_checked_sources(folders: list[Path]) -> tuple[list[Source], list[TransitionModel]]:
    """The sources of `folders` and their transition models, all on the first one's spaces (UsageError)."""
    try:
        sources = [load_source(folder) for folder in folders]
        check_sources(sources, sources[0].observation_space, sources[0].action_space)
    except (FileNotFoundError, SourceLoadError, SpaceMismatchError, TransitionModelLoadError) as err:
        raise UsageError(f"--sources: {err}") from err
    models = []
    for folder, source in zip(folders, sources, strict=True):
        if source.transition_model is None:
            raise UsageError(f"--sources: no transition.pt in {folder} (fit the source's context model first)")
        models.append(source.transition_model)
    return sources, models


def load_checked_data(
    dataset: str, observation_space: gym.Space, action_space: gym.Space, min_transitions: int
) -> ContextData:
    """The dataset, checked against the sources' spaces (UsageError naming the field)."""
    try:
        data = load_context_data(dataset)
        check_context_data(data, observation_space, action_space, min_transitions=min_transitions)
    except DatasetError as err:
        raise UsageError(f"--dataset {dataset}: {err}") from err
    return data


def compute_weights(args: argparse.Namespace) -> WeightsReport:
    """Everything `weights` reports, from parsed arguments (UsageError for bad input)."""
    if not 0 < args.level < 1:
        raise UsageError(f"--level must be in (0, 1), got {args.level}")
    sources, models = load_checked_sources(args.sources)
    data = load_checked_data(args.dataset, sources[0].observation_space, sources[0].action_space,
                             args.min_transitions)  # fmt: skip
    t = data.transitions
    errors = prediction_errors(models, t, reduction=args.reduction)
    interval = weight_interval(models, t, reduction=args.reduction, temperature=args.temperature,
                               level=args.level, resamples=args.resamples, seed=args.seed)  # fmt: skip
    names = [s.name for s in sources]
    return WeightsReport(
        names, errors.tolist(), similarity_weights(errors, args.temperature).tolist(), interval.tolist(),
        args.level, args.temperature, args.reduction, str(args.dataset), data_report(names, models, t),
    )  # fmt: skip


def print_report(report: WeightsReport) -> None:
    """The weights table, then the data report's size and warnings."""
    data = report.data
    print(f"dataset {report.dataset}: {data.transitions} transitions in {data.episodes} episodes")
    print(f"| source | error | weight | {report.level:.0%} interval | outside training inputs |")
    print("|---|---|---|---|---|")
    for name, e, w, (lo, hi) in zip(report.sources, report.errors, report.weights, report.interval, strict=True):
        print(f"| {name} | {e:.4g} | {w:.3f} | [{lo:.3f}, {hi:.3f}] | {data.outside[name]:.1%} |")
    for line in data.warnings():
        print(f"warning: {line}")


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``python -m carol``."""
    args = build_parser().parse_args(argv)
    try:
        if args.json is not None:
            check_output_file(args.json, "--json", args.force)
        report = compute_weights(args)
    except UsageError as err:
        fail(str(err))
    print_report(report)
    if args.json is not None:
        write_json(args.json, report.to_dict())
