"""Adapt the shipped sources to a held-out terrain with CARoL and compare against the baselines.

    python -m offroad_sim.adapt --target rock [--sources policies/concrete policies/grass] [--seeds 0 1 2]
    python -m offroad_sim.adapt --target rock --weights weights.json   # weights from `python -m carol weights`
    python -m offroad_sim.adapt --resume runs/adapt-rock

Pipeline per seed (see offroad_sim.adaptation): context trials with the explorer -> similarity weights
-> CARoL (Algorithm 1), CARoL+ (PPO loss added), PD (equal weights) and LfS (no knowledge, the sources' PPO
recipe), all on the same budget (10 iterations x 8 episodes by default) -> evaluation of every method and each
source (SK) on the same held-out episodes. With --weights
FILE.json (the --json of `python -m carol weights`, e.g. on a recorded robot dataset: docs/real-robot.md) the
context trials are skipped and those weights are used. The run folder receives config.json, weights.json,
results.json, episodes.csv, summary.md, curves.png and models/<method>-seed<k>.zip.

The seeds run as tasks of runkit.sweep (docs/scale.md): in --workers processes (default one per core; each
seed is seeded by itself alone, so the numbers do not depend on the worker count), or as Ray tasks with
--backend ray. Each finished unit (a seed's weights, one SK evaluation, one adapted method) is kept at once in
parts/seed<k>/; Ctrl-C or SIGTERM stops the run, and --resume RUN continues it (with the settings recorded in
its config.json) to the same final numbers as an uninterrupted run. From Python:
offroad_sim.adaptation.run.adapt(AdaptConfig(...), sources, seeds).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from offroad_sim.adaptation.config import EXPLORERS, REDUCTIONS, AdaptConfig
from offroad_sim.adaptation.run import DEFAULT_SOURCES, default_out
from offroad_sim.cli.common import (
    FRICTION,
    add_context_budget_arguments,
    add_rerun_argument,
    add_run_folder_arguments,
    add_sweep_arguments,
    check_context_budget,
    check_rerun_target,
    check_run_kind,
)
from offroad_sim.seeds import PIPELINE_STRIDE
from offroad_sim.training.config import default_n_envs
from runkit.cli import (
    ArgumentParser,
    check_input_dir,
    check_input_file,
    check_output_dir,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
)
from runkit.errors import UsageError, fail
from runkit.interrupts import Interrupted
from terrains import PRESETS


def build_parser() -> ArgumentParser:
    d = AdaptConfig()
    p = ArgumentParser(prog="python -m offroad_sim.adapt", description=__doc__)
    p.add_argument("--target", choices=PRESETS, default=d.target, help="target terrain preset")
    p.add_argument(
        "--sources",
        nargs="+",
        type=Path,
        default=list(DEFAULT_SOURCES),
        help="source folders (model.zip + transition.pt)",
    )
    p.add_argument(
        "--friction",
        type=FRICTION,
        default=None,
        help=f"override the target's friction, in {FRICTION.interval} (default: the preset's)",
    )
    p.add_argument(
        "--explorer",
        choices=EXPLORERS,
        default=d.explorer,
        help="who drives the context trials: manoeuvres (the context explorer the sources' models were "
        "fitted on: pursuit, launches, steering steps), scripted pursuit + noise, uniform random actions, "
        "or the first source's policy + noise",
    )
    p.add_argument(
        "--explorer-noise", type=nonnegative_float, default=d.explorer_noise, help="explorer action noise std"
    )
    add_context_budget_arguments(p, "context-")
    p.add_argument(
        "--weights",
        type=Path,
        default=d.weights_file,
        metavar="FILE.json",
        help="use these weights (the --json of `python -m carol weights`) instead of context trials",
    )
    add_method_arguments(p, d)
    add_run_folder_arguments(
        p, "runs/adapt-<target>", "run folder", "with its recorded settings, keeping its finished parts"
    )
    add_sweep_arguments(
        p,
        f"worker processes, one seed each (default: one per core, {default_n_envs()}; 1 with "
        "--rerun, which records in this process: with several --seeds it needs --workers 1, and "
        "always --backend local)",
        default=None,
    )
    add_rerun_argument(p, "the weights, the adaptation curves and one evaluation episode per method")
    p.add_argument("--no-progress", action="store_true", help="disable progress bars (off with several workers)")
    return p


def add_method_arguments(p: argparse.ArgumentParser, d: AdaptConfig) -> None:
    """The flags of eq. 3-5, the adaptation budget, the compared methods and the seeds (defaults: `d`)."""
    p.add_argument(
        "--reduction",
        choices=REDUCTIONS,
        default=d.reduction,
        help="eq. 3 over samples: huber (robust), median, mean, or sum (as written in the paper)",
    )
    p.add_argument("--space", choices=("normalized", "raw"), default=d.space, help="error space of eq. 3")
    p.add_argument("--temperature", type=positive_float, default=d.temperature, help="softmax temperature of eq. 4")
    p.add_argument("--quality-eta", type=nonnegative_float, default=d.quality_eta,
                   help="quality-aware weights for CARoL and CARoL+: w_i ~ exp(-L_i / T + eta * A_i), A_i source i's "
                        "success in --quality-episodes trials on the target minus the sources' mean (0: plain "
                        "CARoL; the benchmark's eta: python -m offroad_sim.online eta)")  # fmt: skip
    p.add_argument(
        "--quality-episodes",
        type=positive_int,
        default=d.quality_episodes,
        help="quality trials per source with --quality-eta > 0 (extra target episodes: this x sources)",
    )
    p.add_argument("--iterations", type=positive_int, default=d.iterations, help="adaptation iterations (paper: 10)")
    p.add_argument(
        "--episodes-per-iteration",
        type=positive_int,
        default=d.episodes_per_iteration,
        help="on-policy episodes per iteration (paper: 8)",
    )
    p.add_argument(
        "--divergence",
        choices=("kl", "softmax"),
        default=d.divergence,
        help="D in eq. 5: exact Gaussian KL or the paper's eq. 6 softmax form",
    )
    p.add_argument("--no-plus", action="store_true", help="skip CARoL+ (CARoL with the PPO loss added)")
    p.add_argument(
        "--lfs-multiplier", type=nonnegative_int, default=d.lfs_multiplier, help="also run LfS with N times the budget"
    )
    p.add_argument("--eval-episodes", type=positive_int, default=d.eval_episodes, help="evaluation episodes per method")
    p.add_argument("--seeds", type=nonnegative_int, nargs="+", default=[0], help="run the whole pipeline for each seed")


def config_from_args(args: argparse.Namespace) -> AdaptConfig:
    """Check the sources and --rerun (UsageError on bad input; the numbers are checked by the parser) and build
    the config."""
    check_rerun_target(args.rerun, force=args.force)
    if len(set(args.seeds)) != len(args.seeds):
        raise UsageError(f"--seeds repeats a seed: {args.seeds}")
    check_context_budget(args, "context-")
    if args.rerun is not None and args.backend != "local":
        raise UsageError("--rerun records in this process: it needs --backend local")
    if args.rerun is not None and len(args.seeds) > 1 and (args.workers or 1) > 1:
        raise UsageError(f"--rerun records in this process: with several --seeds it needs --workers 1, "
                         f"got --workers {args.workers}")  # fmt: skip
    for source in args.sources:
        if not (source / "model.zip").is_file():
            raise UsageError(f"source {source} has no model.zip (train and export one: see README)")
        if not (source / "transition.pt").is_file():
            raise UsageError(f"source {source} has no transition.pt (python -m offroad_sim.context fit)")
    if args.quality_episodes > PIPELINE_STRIDE:
        raise UsageError(f"--quality-episodes {args.quality_episodes}: at most {PIPELINE_STRIDE} (a phase's seeds)")
    if args.weights is not None:
        if args.quality_eta > 0:
            raise UsageError("--quality-eta tilts the measured context's errors: it cannot be used with --weights")
        check_weights_file(args.weights, args.sources)
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(AdaptConfig) if hasattr(args, f.name)}
    return AdaptConfig(**values, weights_file=args.weights, plus=not args.no_plus)


def check_weights_file(path: Path, folders: list[Path]) -> None:
    """UsageError unless `path` is a readable weights file of `python -m carol weights` for the sources in
    `folders` (loads them: after the cheaper checks)."""
    check_input_file(path, "--weights")
    from carol import read_weights
    from offroad_sim.sources.loading import load_sources

    names = [s.name for s in load_sources(folders)]  # a SourceError is the sources' own UsageError
    try:
        read_weights(path, names)
    except ValueError as err:
        raise UsageError(f"--weights {err}") from None


def recorded_run(out: Path) -> dict[str, Any]:
    """The config.json of run folder `out`; UsageError if it cannot be resumed."""
    check_input_dir(out, "--resume")
    check_run_kind(out, "offroad_sim.adapt")
    try:
        record = json.loads((out / "config.json").read_text())
    except (OSError, ValueError) as err:
        raise UsageError(f"cannot resume {out}: unreadable config.json ({type(err).__name__}: {err})") from None
    if "args" not in record:
        raise UsageError(f"cannot resume {out}: its config.json records no command-line arguments (a run started "
                         "from Python: offroad_sim.adaptation.run.adapt(..., resume=True) continues it)")  # fmt: skip
    return record


def resumed_args(args: argparse.Namespace, given: set[str]) -> argparse.Namespace:
    """The recorded command line of the run in `args.resume`; UsageError if a flag in `given` asks for another
    value (a resumed run keeps its settings)."""
    record = recorded_run(args.resume)
    if args.out is not None and args.out.resolve() != args.resume.resolve():
        raise UsageError(f"--out {args.out} differs from the resumed run {args.resume}; a run resumes in place")
    recorded = argparse.Namespace(**record["args"])
    for name in sorted(given - RESUME_FREE):
        new, old = getattr(args, name), getattr(recorded, name, None)
        if _jsonable(new) != old:
            raise UsageError(f"--{name.replace('_', '-')} {_jsonable(new)} differs from the run's {old} "
                             f"({args.resume / 'config.json'}); a resumed run keeps its settings")  # fmt: skip
    recorded.sources = [Path(p) for p in recorded.sources]
    recorded.weights = None if getattr(recorded, "weights", None) is None else Path(recorded.weights)
    for name in RESUME_FREE:
        setattr(recorded, name, getattr(args, name))
    recorded.out = args.resume
    return recorded


RESUME_FREE = {"resume", "no_progress", "rerun", "out", "force", "workers", "backend", "address"}
"""Flags a resume may set: everything else comes from the run's config.json."""


def _jsonable(value: Any) -> Any:
    """`value` as config.json records it (paths as strings)."""
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, list):
        return [_jsonable(v) for v in value]
    return value


def main(argv: list[str] | None = None) -> None:
    parser = build_parser()
    args = parser.parse_args(argv)
    words = sys.argv[1:] if argv is None else argv
    try:
        if args.resume is not None:
            args = resumed_args(args, parser.given_dests(argv))
        else:
            args.out = args.out or default_out(AdaptConfig(target=args.target))
            hint = f"(or continue it with --resume {args.out})" if (args.out / "config.json").is_file() else ""
            check_output_dir(args.out, "--out", args.force, hint=hint)
        cfg = config_from_args(args)
        from offroad_sim.adaptation.run import adapt  # imports torch: after the argument checks

        adapt(cfg, args.sources, args.seeds, args.out, resume=args.resume is not None, force=args.force,
                     workers=args.workers, backend=args.backend, address=args.address, progress=not args.no_progress,
                     rerun=args.rerun, command="python -m offroad_sim.adapt " + " ".join(words),
                     args={k: _jsonable(v) for k, v in vars(args).items() if k not in RESUME_FREE},
                     on_seed=print_weights(args.sources))  # fmt: skip
    except UsageError as err:
        fail(str(err))
    except Interrupted as stop:
        done = sum(1 for _ in (args.out / "parts").rglob("*.json"))
        print(f"\n{stop}: stopped with {done} finished parts kept in {args.out / 'parts'}; "
              f"resume with: python -m offroad_sim.adapt --resume {args.out}", file=sys.stderr)  # fmt: skip
        raise SystemExit(stop.exit_code) from None
    print((args.out / "summary.md").read_text())
    print(f"run folder: {args.out}")


def print_weights(folders: list[Path]) -> Any:
    """on_seed of `adapt`: print a finished seed's CARoL weights (eq. 4's, or quality-aware), one line."""
    names = [folder.name for folder in folders]

    def show(run: Any) -> None:  # an offroad_sim.adaptation.pipeline.SeedResult
        weights = ", ".join(f"{n} {w:.3f}" for n, w in zip(names, run.weights, strict=True))
        print(f"seed {run.seed}: CARoL's weights {weights}", flush=True)

    return show


if __name__ == "__main__":
    main()
