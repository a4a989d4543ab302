"""Argument parsing and the subcommands of ``python -m experiments.carracing``.

Every argument is checked before any work starts (numbers and targets at parse time, folders and files
before any training): bad input prints one line ``error: ...`` and exits with code 2, and nothing is
overwritten. The parser needs only the light settings and tasks; each subcommand imports torch, SB3 and
carol when it runs.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from experiments import cli
from experiments.carracing.adaptation_cli import add_commands, quick_compare
from experiments.carracing.settings import (
    CONTEXT_SEEDS,
    CONTEXT_STEPS,
    DEFAULT_SOURCES,
    EVAL_SEED,
    REDUCTION,
    SOURCE_PPO,
    TEMPERATURE,
    SourceSettings,
)
from experiments.carracing.tasks import SOURCE_TASKS, TARGET_TASKS, target_argument
from experiments.lunarlander import cli_common
from runkit.cli import check_input_dir, check_output_dir, check_output_file, positive_float
from runkit.errors import UsageError
from runkit.runs import write_json

DEFAULT_RESULTS = Path("benchmarks/results/carracing")
DESCRIPTION = (
    "The paper's CarRacing experiment (road friction): train PPO sources and their transition models, and "
    "compute the context weights (Table IV). See docs/results/carracing.md."
)
#: Help texts of flags that several subcommands share.
SOURCES_HELP = "root of the sources (SOURCES/T1..T3)"
#: PPO env steps per source by default (sized from the measured feature throughput, docs/results/carracing.md).
DEFAULT_STEPS = 600_000
#: --quick: the whole pipeline with tiny budgets (a smoke test of a few minutes; numbers meaningless).
QUICK = {"timesteps": 4_096, "n_steps": 128, "checkpoint_every": 2_048, "eval_episodes": 2,
         "transition_steps": 2_000, "transition_epochs": 5, "context_steps": 500, "context_seeds": 2}  # fmt: skip


def command_line() -> str:
    """The command that is running, as a user would type it."""
    return "python -m experiments.carracing " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def _train_one(job: tuple[str, SourceSettings, Path, str]) -> dict[str, Any]:
    from experiments.carracing.sources import train_source

    name, settings, folder, command = job
    folder.mkdir(parents=True, exist_ok=True)
    body = {**train_source(name, SOURCE_TASKS[name], settings, folder), "command": command}
    cli_common.write_card(folder, body)
    summary = body["own_task_return"]
    print(f"[{name}] done: own-friction return {summary['mean']:.1f} +- {summary['std']:.1f} -> {folder}", flush=True)
    return body


def pending_sources(folders: dict[str, Path], settings: SourceSettings, force: bool) -> dict[str, Path]:
    """The folders still to train: those not finished with ``settings`` (a finished source's checkpoint
    holds at least ``settings.timesteps`` steps). UsageError before any work for a folder that cannot be
    written, a checkpoint made with other settings, or a source without a checkpoint to continue, unless
    ``force``."""
    from experiments.lunarlander import checkpoints

    pending = {}
    for name, folder in folders.items():
        check_output_dir(folder, "--out", force=True)  # a file in the way or an unwritable place
        state = None if force else checkpoints.read_state(checkpoints.checkpoint_folder(folder))
        if state is not None and not checkpoints.same_settings(state, settings):
            raise UsageError(f"{folder} holds a checkpoint made with other settings; pass --force to start over")
        if state is None:
            cli_common.check_writable(folder, force)
        finished = state is not None and state["steps"] >= settings.timesteps
        if finished and (folder / cli_common.CARD_FILE).is_file():
            print(f"[{name}] already trained ({state['steps']} steps) in {folder}", flush=True)
        else:
            pending[name] = folder
    return pending


def train_sources(names: list[str], settings: SourceSettings, root: Path, *, force: bool, jobs: int) -> None:
    """Train the sources ``names`` into ROOT/NAME: finished ones are kept, checkpoints of the same settings
    continue (also a finished run given more timesteps); --force starts over."""
    from experiments.lunarlander import checkpoints

    folders = pending_sources({name: root / name for name in names}, settings, force)
    if force:
        for folder in folders.values():
            checkpoints.remove(checkpoints.checkpoint_folder(folder))
    cli_common.run_jobs(_train_one, [(n, settings, f, command_line()) for n, f in folders.items()], jobs)


def run_sources(args: argparse.Namespace) -> int:
    """Train the PPO source of each named task (one process per --jobs); a folder holding a checkpoint of
    the same settings continues from it."""
    settings = SourceSettings(timesteps=args.timesteps, seed=args.seed, ppo=replace(SOURCE_PPO, gamma=args.gamma))
    if args.transition_steps:
        settings = replace(settings, transition_steps=args.transition_steps)
    train_sources(args.target, settings, args.out, force=args.force, jobs=args.jobs)
    return 0


def run_weights(args: argparse.Namespace) -> int:
    """The context weights of every target over --context-seeds seeds, next to the paper's Table IV; one
    result file per target in OUT/units (a rerun keeps finished ones), then OUT/weights.json."""
    check_input_dir(args.sources, "--sources")
    check_output_dir(args.out, "--out", force=True)  # an existing folder is resumed
    from experiments.carracing import context

    models = context.load_transition_models(args.sources)
    study = context.WeightsStudy(args.context_steps, list(range(args.context_seeds)), args.temperature, REDUCTION)
    record = context.weights_record(models, args.targets or list(TARGET_TASKS), study, args.out,
                                    context.model_digests(args.sources), force=args.force)  # fmt: skip
    print(context.format_weights(record), flush=True)
    write_json(args.out / "weights.json", {**record, **cli_common.provenance(), "command": command_line()})
    return 0


def run_transitions(args: argparse.Namespace) -> int:
    """Fit the transition model of each named source task into SOURCES/NAME (transition.pt, transition.json;
    a trained source's model card takes the new entry), with the sources' data recipe; no policy needed."""
    import json

    from experiments.carracing import context

    folders = {name: args.sources / name for name in args.target}
    for folder in folders.values():
        check_output_dir(folder, "--sources", force=True)
        if (folder / "transition.pt").exists() and not args.force:
            raise UsageError(f"{folder / 'transition.pt'} already exists; pass --force to overwrite it")
    for name, folder in folders.items():
        entry = context.fit_and_save_transition(name, folder, args.transition_steps,
                                                SourceSettings.transition_epochs, args.seed)  # fmt: skip
        card = folder / cli_common.CARD_FILE
        if card.is_file():
            write_json(card, {**json.loads(card.read_text()), "transition_model": entry,
                              "transition_command": command_line()})  # fmt: skip
        print(
            f"[{name}] transition model: val MSE {entry['val_mse_raw']:.3g} (no change "
            f"{entry['val_nochange_mse_raw']:.3g}) on {entry['samples']} samples -> {folder}",
            flush=True,
        )
    return 0


def run_throughput(args: argparse.Namespace) -> int:
    """Env steps per second of one process, pixel and feature observation, random actions."""
    if args.json:
        check_output_file(args.json, "--json", args.force, suffixes=(".json",))
    from experiments.carracing.throughput import measure

    record = measure(args.steps)
    for observation, rate in record["steps_per_second"].items():
        print(f"{observation:>8}: {rate:8.0f} env steps/s", flush=True)
    if args.json:
        write_json(args.json, {**record, **cli_common.provenance(), "command": command_line()})
    return 0


def run_sk(args: argparse.Namespace) -> int:
    """Each source on each target, deterministic and sampled actions (one process per source with --jobs)."""
    check_input_dir(args.sources, "--sources")
    if args.json:
        check_output_file(args.json, "--json", args.force, suffixes=(".json",))
    for name in SOURCE_TASKS:
        if not (args.sources / name / "model.zip").is_file():
            raise UsageError(f"no trained source {name} in {args.sources / name}; train it with the sources command")
    from experiments.carracing import sk

    targets = args.targets or ["b", "d", "g"]
    jobs = [(args.sources / name, targets, args.episodes, args.seed) for name in SOURCE_TASKS]
    matrix = dict(zip(SOURCE_TASKS, cli_common.run_jobs(sk.source_row, jobs, args.jobs), strict=True))
    print(sk.format_sk(matrix), flush=True)
    if args.json:
        write_json(args.json, {"episodes": args.episodes, "seed": args.seed, "matrix": matrix,
                               **cli_common.provenance(), "command": command_line()})  # fmt: skip
    return 0


def run_report(args: argparse.Namespace) -> int:
    """Print the sources table (model cards under --sources) and the weights table (--out/weights.json)."""
    check_input_dir(args.sources, "--sources")
    check_input_dir(args.out, "--out")
    from experiments.carracing.report import report

    text = report(args.sources, args.out)
    if not text:
        raise UsageError(f"no trained source under {args.sources} and no {args.out / 'weights.json'}")
    print(text, flush=True)
    return 0


def run_all(args: argparse.Namespace) -> int:
    """Sources (trained where a folder has no model card; with --quick tiny ones in OUT/sources), then the
    weights table in OUT, with --quick a tiny adaptation study in OUT/adaptation, and the report."""
    sources = args.out / "sources" if args.quick else args.sources
    check_output_dir(args.out, "--out", force=True)
    settings = SourceSettings(timesteps=DEFAULT_STEPS)
    context_steps, seeds = CONTEXT_STEPS, CONTEXT_SEEDS
    if args.quick:
        keys = ("timesteps", "checkpoint_every", "eval_episodes", "transition_steps", "transition_epochs")
        ppo = replace(settings.ppo, n_steps=QUICK["n_steps"])
        settings = replace(settings, ppo=ppo, **{k: QUICK[k] for k in keys})
        context_steps, seeds = QUICK["context_steps"], QUICK["context_seeds"]
    missing = [n for n in SOURCE_TASKS if not (sources / n / cli_common.CARD_FILE).is_file()]  # a card: trained
    train_sources(missing, settings, sources, force=False, jobs=args.jobs)
    argv = ["weights", "--sources", str(sources), "--out", str(args.out), "--context-steps", str(context_steps),
            "--context-seeds", str(seeds)] + (["--force"] if args.force else [])  # fmt: skip
    run_weights(build_parser().parse_args(argv))
    if args.quick:
        quick_compare(sources, args.out / "adaptation", args.jobs, args.force)
    return run_report(build_parser().parse_args(["report", "--sources", str(sources), "--out", str(args.out)]))


def build_parser() -> argparse.ArgumentParser:
    parser, sub = cli.experiment_parser("carracing", DESCRIPTION)

    src = sub.add_parser("sources", help="train PPO source policies + transition models (T1..T3)")
    cli.add_tasks(src, "--target", SOURCE_TASKS, "source tasks to train (T1..T3 = road friction 0.5, 1.0, 2.0)")
    cli.add_count(src, "--timesteps", DEFAULT_STEPS, "PPO env steps per source")
    cli.add_count(src, "--transition-steps", None, "explorer env steps of data for each transition model "
              f"(default {SourceSettings.transition_steps})")  # fmt: skip
    cli.add_discount(src, SOURCE_PPO.gamma, "PPO's discount factor in [0, 1)")
    cli.add_seed(src, 0, "seed of PPO, its envs and the data")
    cli.add_jobs(src, "sources trained")
    cli.add_folder(src, "--out", DEFAULT_SOURCES, "root folder; each source goes to OUT/TASK")
    cli.add_switch(src, "--force", "overwrite sources (and checkpoints) that exist")
    src.set_defaults(run=run_sources)

    trn = sub.add_parser("transitions", help="fit the transition models of the source tasks (no policy needed)")
    cli.add_tasks(trn, "--target", SOURCE_TASKS, "source tasks")
    cli.add_count(trn, "--transition-steps", SourceSettings.transition_steps, "explorer env steps of data per model")
    cli.add_seed(trn, 0, "seed of the data and the fit")
    cli.add_folder(trn, "--sources", DEFAULT_SOURCES, "root folder; models go to SOURCES/TASK")
    cli.add_switch(trn, "--force", "overwrite transition models that exist")
    trn.set_defaults(run=run_transitions)

    wts = sub.add_parser("weights", help="the context weights of every target next to the paper's Table IV")
    cli.add_folder(wts, "--sources", DEFAULT_SOURCES, SOURCES_HELP)
    cli.add_targets(wts, target_argument, "targets a..h or frictions > 0 (e.g. 0.35); default a..h")
    cli.add_count(wts, "--context-steps", CONTEXT_STEPS, "explorer env steps of context per target and seed")
    cli.add_count(wts, "--context-seeds", CONTEXT_SEEDS, "context seeds 0..N-1")
    wts.add_argument("--temperature", type=positive_float, default=TEMPERATURE, help="softmax temperature (eq. 4)")
    cli.add_folder(wts, "--out", DEFAULT_RESULTS, "results folder: OUT/units/TARGET.json per target, OUT/weights.json")
    cli.add_switch(wts, "--force", "recompute finished targets (else kept; others refused)")
    wts.set_defaults(run=run_weights)

    thr = sub.add_parser("throughput", help="env steps per second of one process, pixels vs features")
    cli.add_count(thr, "--steps", 2000, "env steps per observation kind")
    cli.add_json(thr, "the rates")
    thr.set_defaults(run=run_throughput)

    skm = sub.add_parser("sk", help="each source applied directly to targets (mean action / sampled actions)")
    cli.add_folder(skm, "--sources", DEFAULT_SOURCES, SOURCES_HELP)
    cli.add_targets(skm, target_argument, "targets a..h or frictions > 0; default b d g (the sources' own frictions)")
    cli.add_count(skm, "--episodes", 20, "episodes per source and target")
    cli.add_seed(skm, EVAL_SEED, "reset seed of the first episode")
    cli.add_jobs(skm, "sources evaluated")
    cli.add_json(skm, "the matrix")
    skm.set_defaults(run=run_sk)

    rep = sub.add_parser("report", help="print the sources table and the weights table as markdown")
    cli.add_folder(rep, "--sources", DEFAULT_SOURCES, SOURCES_HELP)
    cli.add_folder(rep, "--out", DEFAULT_RESULTS, "results folder holding weights.json")
    rep.set_defaults(run=run_report)

    all_ = sub.add_parser("all", help="sources where missing, then the weights table")
    cli.add_switch(
        all_,
        "--quick",
        "smoke test: tiny sources in OUT/sources, 2 context seeds, a tiny adaptation "
        "study in OUT/adaptation (a few minutes)",
    )
    cli.add_folder(all_, "--sources", DEFAULT_SOURCES, "root of the sources (not with --quick)")
    cli.add_jobs(all_, "sources trained")
    cli.add_folder(all_, "--out", DEFAULT_RESULTS, "results folder")
    cli.add_switch(all_, "--force", "recompute finished weights units")
    all_.set_defaults(run=run_all)
    add_commands(sub)
    return parser
