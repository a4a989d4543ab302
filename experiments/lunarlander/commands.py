"""Argument parsing and the subcommands of ``python -m experiments.lunarlander``.

Every argument is checked before any work starts (numbers at parse time; folders and files, and the
sources' policies and transition models against the lander's observation and action sizes, before any
training): bad input prints one line ``error: ...`` and exits with code 2. The parser needs only the light
experiments.lunarlander.settings; each subcommand imports torch, SB3 and carol when it runs.
"""

from __future__ import annotations

import argparse
import json
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

from experiments import cli
from experiments.lunarlander import cli_common
from experiments.lunarlander.settings import (
    CONTEXT_STEPS,
    METHODS,
    REDUCTION,
    REDUCTIONS,
    SK_SEED,
    TEMPERATURES,
    AdaptSettings,
    SourceSettings,
)
from experiments.lunarlander.tasks import OWN_TARGET, SOURCE_TASKS, TARGET_TASKS, ordered_targets, target_name
from runkit.cli import (
    ArgumentParser,
    add_field_flags,
    check_input_dir,
    check_output_dir,
    check_output_file,
    field_flag_values,
    nonnegative_int,
    positive_float,
    positive_int,
)
from runkit.errors import UsageError
from runkit.locking import exclusive_lock
from runkit.provenance import source_digests
from runkit.runs import prepare_output_dir, write_json
from runkit.sweep import add_backend_arguments, run_shared_tasks

DEFAULT_SOURCES = Path("policies/lunarlander")
DEFAULT_OUT = Path("runs/lunarlander")
DESCRIPTION = (
    "The paper's LunarLander experiment (gravity x constant wind): train sources, compute the context weights "
    "(Table III) and compare CARoL, CARoL+, PD, LfS and SK. See docs/results/lunarlander.md."
)
#: Help texts of flags that several subcommands share.
SOURCES_HELP = "root of the sources (SOURCES/ALGORITHM/T1..T4; default policies/lunarlander)"
OUT_HELP = "results folder (default runs/lunarlander)"
TARGETS_HELP = "targets a..j or g,F_w (e.g. -7.5,4)"
DEFAULT_STEPS = {"td3": 200_000, "dqn": 150_000}
#: Env steps per adaptation run (the budget of this 2-core reproduction; the paper ran 10,000 episodes).
DEFAULT_ADAPT_STEPS = {"td3": 8_000, "dqn": 10_000}
#: Targets of the value-based (Algorithm 2) comparison by default: in the hull (f, g) and outside it (i).
DQN_TARGETS = ["f", "g", "i"]
#: The flags of `compare` that set AdaptSettings fields of the same name (their defaults), beside --timesteps.
ADAPT_FLAGS = (
    ("--eval-every", positive_int, "env steps between evaluations of the target policy"),
    ("--eval-episodes", positive_int, "deterministic episodes per evaluation"),
    ("--final-eval-episodes", positive_int, "deterministic episodes of the final evaluation"),
    ("--learning-starts", nonnegative_int, "random-action steps before the first update"),
    ("--maml-iterations", positive_int, "MAML's Reptile iterations over the source tasks"),
    ("--maml-inner-timesteps", positive_int, "env steps per Reptile iteration, on one source task"),
)
#: --quick: a smoke test of the whole pipeline in a few minutes (numbers meaningless); QUICK_ADAPT its runs.
QUICK = {
    "source_steps": 1_000,
    "transition_steps": 1_000,
    "targets": ["a", "i"],
    "dqn_targets": ["i"],
    "seeds": [0],
    "sk_episodes": 2,
}
QUICK_ADAPT = AdaptSettings(timesteps=600, eval_every=300, eval_episodes=2, final_eval_episodes=3, learning_starts=300,
                            maml_iterations=2, maml_inner_timesteps=600)  # fmt: skip


class _Parser(ArgumentParser):
    """runkit's parser, reading a "g,F_w" target with a negative gravity (e.g. -7.5,4) as a value, not as an
    option (argparse takes only plain negative numbers for values)."""

    def _parse_optional(self, arg_string: str):  # type: ignore[no-untyped-def]
        if _WRITTEN_OUT_TARGET.match(arg_string):
            return None
        return super()._parse_optional(arg_string)


_WRITTEN_OUT_TARGET = re.compile(r"^-[0-9.]+,[-+0-9.eE]*$")


def target_argument(text: str) -> str:
    """argparse type of --targets: a..j or "g,F_w", as its canonical name (tasks.target_name)."""
    try:
        return target_name(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def load_checked_sources(root: Path, algorithm: str) -> list:
    """The sources T1..T4 of ``algorithm`` under ``root``, their policies and transition models checked
    against the lander's spaces (UsageError naming the file on a missing, unreadable or mismatched one)."""
    import carol
    from experiments.lunarlander.context import load_sources
    from experiments.lunarlander.env import make_lunar_lander
    from experiments.lunarlander.sources import continuous

    try:
        sources = load_sources(root, algorithm)
        env = make_lunar_lander(*SOURCE_TASKS["T1"], continuous=continuous(algorithm))
        carol.check_sources(sources, env.observation_space, env.action_space)
    except (FileNotFoundError, carol.SourceLoadError, carol.SpaceMismatchError, carol.TransitionModelLoadError) as err:
        raise UsageError(str(err)) from None
    return sources


def _train_one(job: tuple[str, SourceSettings, Path, str]) -> dict[str, Any]:
    from experiments.lunarlander.sources import train_source

    name, settings, folder, command = job
    folder.mkdir(parents=True, exist_ok=True)
    body = train_source(name, SOURCE_TASKS[name], settings, folder)
    body["command"] = command
    cli_common.write_card(folder, body)
    summary = body["own_task_return"]
    print(
        f"[{settings.algorithm} {name}] done: own-task return {summary['mean']:.1f} +- {summary['std']:.1f}, "
        f"solved {summary['solved_fraction']:.0%} -> {folder}",
        flush=True,
    )
    return body


def run_sources(args: argparse.Namespace) -> int:
    """Train the TD3 or DQN source for each named task (one process per --jobs); a source whose folder holds a
    checkpoint of the same settings continues from it (--force starts over)."""
    from experiments.lunarlander import checkpoints
    from experiments.lunarlander.sources import recipe_settings

    default_steps = DEFAULT_STEPS[args.algorithm] if args.recipe == "paper" else None
    try:
        settings = recipe_settings(args.recipe, args.algorithm, timesteps=args.timesteps or default_steps,
                                   seed=args.seed, paper_net=args.paper_net, gamma=args.gamma)  # fmt: skip
    except ValueError as err:
        raise UsageError(f"--recipe: {err}") from None
    if args.transition_steps:
        settings = replace(settings, transition_steps=args.transition_steps)
    settings = replace(settings, keep_best=args.keep_best, curve_episodes=args.curve_episodes)
    folders = {name: args.out / args.algorithm / name for name in args.tasks}
    for folder in folders.values():
        check_output_dir(folder, "--out", force=True)  # a file in the way or an unwritable place
        state = checkpoints.read_state(checkpoints.checkpoint_folder(folder))
        if state is not None and not args.force and not checkpoints.same_settings(state, settings):
            raise UsageError(f"{folder} holds a checkpoint made with other settings; pass --force to start over")
        if state is None or args.force:  # resuming a run goes on over the source it was started to replace
            cli_common.check_writable(folder, args.force)
    if args.force:
        for folder in folders.values():
            checkpoints.remove(checkpoints.checkpoint_folder(folder))
    command = cli_common.command_line()
    cli_common.run_jobs(
        _train_one, [(n, settings, f, command) for n, f in folders.items()], args.jobs, args.backend, args.address
    )
    return 0


def _refit_one(job: tuple[str, Path, str]) -> None:
    from experiments.lunarlander.sources import refit_transition

    name, folder, command = job
    card = json.loads((folder / cli_common.CARD_FILE).read_text())
    settings = SourceSettings(**card["settings"])
    fit = refit_transition(folder, SOURCE_TASKS[name], settings)
    cli_common.write_card(folder, {**card, "transition_model": fit, "transition_command": command})
    print(
        f"[{settings.algorithm} {name}] transition model: val MSE {fit['val_mse_raw']:.3g} "
        f"(no-change {fit['val_nochange_mse_raw']:.3g}) on {fit['samples']} samples",
        flush=True,
    )


def run_transitions(args: argparse.Namespace) -> int:
    """Refit the transition models of trained sources (same data recipe as `sources`)."""
    check_input_dir(args.sources, "--sources")
    folders = {name: args.sources / args.algorithm / name for name in args.tasks}
    for folder in folders.values():
        if not (folder / cli_common.CARD_FILE).is_file():
            raise UsageError(f"no trained source in {folder}; train it with the `sources` command")
    command = cli_common.command_line()
    cli_common.run_jobs(
        _refit_one, [(n, f, command) for n, f in folders.items()], args.jobs, args.backend, args.address
    )
    return 0


def _sources_for_study(args: argparse.Namespace) -> list:
    """The checks of `weights`, `calibrate` and `sk` before any work (--sources, --json without --force),
    then the checked sources of --algorithm."""
    check_input_dir(args.sources, "--sources")
    if args.json is not None:
        check_output_file(args.json, "--json", args.force)
    return load_checked_sources(args.sources, args.algorithm)


def run_online(args: argparse.Namespace) -> int:
    """Online weights against weights fixed from the first steps, with gravity or wind changed mid-episode."""
    check_input_dir(args.sources, "--sources")
    if args.json is not None:
        check_output_file(args.json, "--json", args.force)
    sources = load_checked_sources(args.sources, "td3")
    from experiments.lunarlander.online import online_report

    report = online_report(sources, args.scenarios, args.episodes, args.switch_step, args.temperature,
                           args.half_life)  # fmt: skip
    print(json.dumps(report, indent=2), flush=True)
    if args.json:
        write_json(args.json, {**report, **cli_common.provenance()})
    return 0


def run_weights(args: argparse.Namespace) -> int:
    """Print (and write) the context-weights table next to the paper's Table III; with several context seeds
    also each weight's interval over them and, on the source tasks a..d, the temperature sensitivity."""
    sources = _sources_for_study(args)
    from experiments.lunarlander import context, weights_study  # after the checks of the arguments

    temperature = context.family_temperature(args.algorithm, args.temperature)
    table = context.weights_table(
        sources,
        args.algorithm,
        steps=args.context_steps,
        seed=args.seed,
        temperature=temperature,
        reduction=args.reduction,
        targets=args.targets,
    )
    print(context.format_weights_table(table), flush=True)
    record: dict[str, Any] = {
        "algorithm": args.algorithm,
        "temperature": temperature,
        "reduction": args.reduction,
        "context_steps": args.context_steps,
        "table": table,
    }
    if args.context_seeds > 1:
        seeds = list(range(args.seed, args.seed + args.context_seeds))
        rows = weights_study.collect_errors(
            sources, args.algorithm, list(table), seeds, steps=args.context_steps, reduction=args.reduction
        )
        summary = weights_study.weights_summary(rows, temperature)
        print(f"\nWeights over context seeds {seeds[0]}..{seeds[-1]}: mean [95% seed-bootstrap interval]\n")
        print(weights_study.format_weights_summary(summary), flush=True)
        if all(t in rows for t in OWN_TARGET):
            print("\nOwn-source weight on the source tasks against the temperature\n")
            print(weights_study.sensitivity_table(rows), flush=True)
        record.update({"context_seeds": seeds, "errors": rows, "summary": summary})
    if args.json:
        write_json(args.json, {**record, **cli_common.provenance()})
    return 0


def run_calibrate(args: argparse.Namespace) -> int:
    """Choose eq. 4's temperature on the held-out calibration tasks (weights_study.choose_temperature)."""
    sources = _sources_for_study(args)
    from experiments.lunarlander import weights_study  # after the checks of the arguments

    seeds = list(range(args.context_seeds))
    rows = weights_study.collect_errors(
        sources,
        args.algorithm,
        list(weights_study.CALIBRATION_TASKS),
        seeds,
        steps=args.context_steps,
        reduction=args.reduction,
    )
    chosen = weights_study.choose_temperature(rows)
    print(weights_study.calibration_table(rows))
    rule = f"every calibration task gives its nearest source a mean weight >= {weights_study.OWN_WEIGHT}"
    if chosen is None:
        print(f"\nno temperature of the grid meets the rule ({rule}); none chosen", flush=True)
    else:
        print(f"\nchosen temperature: {chosen:g} (the largest of the grid at which {rule})", flush=True)
    if args.json:
        write_json(
            args.json,
            {
                "algorithm": args.algorithm,
                "reduction": args.reduction,
                "context_seeds": seeds,
                "context_steps": args.context_steps,
                "calibration_tasks": weights_study.CALIBRATION_TASKS,
                "chosen_temperature": chosen,
                "errors": rows,
                **cli_common.provenance(),
            },
        )
    return 0


def run_sk(args: argparse.Namespace) -> int:
    """The SK matrix: each source on each target, 1000-step episodes (one process per source)."""
    _sources_for_study(args)
    from experiments.lunarlander import sk_matrix  # after the checks of the arguments

    targets = args.targets or list(TARGET_TASKS)
    jobs = [(args.sources / args.algorithm / name, args.algorithm, targets, args.episodes, args.seed)
            for name in SOURCE_TASKS]  # fmt: skip
    rows = cli_common.run_jobs(sk_matrix.source_row, jobs, args.jobs, args.backend, args.address)
    record = sk_matrix.summary(dict(zip(SOURCE_TASKS, rows, strict=True)), args.episodes, args.seed)
    print(sk_matrix.format_matrix(record["matrix"]))
    print(f"\nown source best on its task: {record['own_source_best']}", flush=True)
    if record["diagonal_margins"]:
        print("\nOwn source minus each other source, paired over the episodes: mean [95% bootstrap interval]\n")
        print(sk_matrix.format_margins(record["diagonal_margins"]), flush=True)
    if args.json:
        write_json(args.json, {**record, "algorithm": args.algorithm, **cli_common.provenance()})
    return 0


def compare(
    algorithm: str,
    targets: list[str],
    methods: list[str],
    seeds: list[int],
    settings: AdaptSettings,
    sources_root: Path,
    out: Path,
    jobs: int,
    sk_episodes: int,
    context_steps: int,
    backend: str,
    address: str | None,
) -> dict:
    """Weights, SK table and every (target, method, seed) run of one algorithm (in ``jobs`` processes, or on
    Ray: runkit.sweep.run_shared_tasks, beside any other call on ``out``); writes summary + figure."""
    from experiments.lunarlander import comparison, context

    sources = load_checked_sources(sources_root, algorithm)
    # The weights and SK files describe every target of the study in `out`, not only this call's `targets`: the
    # report reads them for all of its runs. Both are recomputed with the current sources on every call, after
    # the finished runs (and meta-initialisations) this call would resume have been checked against them. The
    # lock makes concurrent calls on one `out` (say one per target) take turns, so none of them writes files
    # read before another call added its targets; they take it again for the report.
    digests = source_digests([sources_root / algorithm / name for name in SOURCE_TASKS])
    lock = comparison.study_lock(out, algorithm)

    def waiting() -> None:
        print(f"another compare call holds {lock}: waiting for its turn", flush=True)

    with exclusive_lock(lock, on_wait=waiting):
        described = ordered_targets(set(targets) | set(comparison.described_targets(out, algorithm)))
        table = context.weights_table(sources, algorithm, steps=context_steps, targets=described)
        jobs_list = [
            (comparison.RunSpec(algorithm, t, m, s), settings, sources_root, out, table[t]["weights"], digests)
            for s in seeds
            for t in targets
            for m in methods
        ]
        for spec, _, _, _, weights, _ in jobs_list:
            comparison.found_run(spec, settings, out, weights, digests)  # UsageError before any work
        if "MAML" in methods:
            for seed in seeds:
                comparison.found_meta_training(out, algorithm, seed, settings)
        write_json(out / f"weights_{algorithm}.json", {"table": table, **cli_common.provenance()})
        print(context.format_weights_table(table), flush=True)
        sk = comparison.source_knowledge(sources_root, algorithm, described, sk_episodes)
        write_json(out / f"sk_{algorithm}.json", sk)
    # Shared tasks: another call on `out` may be computing some of them; each is computed by one call only.
    if "MAML" in methods:  # one meta-initialisation per seed, shared by every target
        run_shared_tasks(comparison.meta_train, [(algorithm, s, settings, out) for s in seeds], jobs, backend, address)
    run_shared_tasks(comparison.run_one, jobs_list, jobs, backend, address)
    with exclusive_lock(lock, on_wait=waiting):  # the last of concurrent calls reports every run
        return write_report(out, algorithm)


def write_report(out: Path, algorithm: str) -> dict:
    """summary_ALG.json, summary_ALG.md and curves_ALG.png from the finished runs in ``out``."""
    from experiments.lunarlander import report
    from experiments.lunarlander.comparison import RESULTS_FOLDER

    runs = report.load_runs(out, algorithm)
    if not runs:
        raise UsageError(f"no finished {algorithm} runs under {out / RESULTS_FOLDER / algorithm}")
    sk_path = out / f"sk_{algorithm}.json"
    sk = json.loads(sk_path.read_text()) if sk_path.is_file() else {}
    summary = report.summarise(runs, sk)
    write_json(out / f"summary_{algorithm}.json", summary)
    text = report.format_summary(summary, sk)
    (out / f"summary_{algorithm}.md").write_text(text + "\n")
    label = "Algorithm 3 (TD3, continuous)" if algorithm == "td3" else "Algorithm 2 (DQN, discrete)"
    report.plot_curves(runs, sk, out / f"curves_{algorithm}.png", f"LunarLander, {label}")
    print(text, flush=True)
    for target, s in summary.items():
        print(f"{target}: {s['claims']}", flush=True)
    return summary


def settings_from(args: argparse.Namespace) -> AdaptSettings:
    """The AdaptSettings of `compare`'s flags (--timesteps by default the algorithm's DEFAULT_ADAPT_STEPS)."""
    timesteps = args.timesteps or DEFAULT_ADAPT_STEPS[args.algorithm]
    return AdaptSettings(timesteps=timesteps, **field_flag_values(args, ADAPT_FLAGS))


def check_budget(settings: AdaptSettings) -> None:
    if settings.eval_every > settings.timesteps:
        raise UsageError(f"--eval-every ({settings.eval_every}) exceeds --timesteps ({settings.timesteps})")


def run_compare(args: argparse.Namespace) -> int:
    """The adaptation comparison of one algorithm (resumes: finished runs are kept unless --force)."""
    settings = settings_from(args)
    check_budget(settings)
    check_input_dir(args.sources, "--sources")
    check_output_dir(args.out, "--out", force=True)  # an existing folder is resumed
    load_checked_sources(args.sources, args.algorithm)  # before --force deletes anything
    if args.force:
        prepare_output_dir(args.out, force=True)
    args.out.mkdir(parents=True, exist_ok=True)
    targets = args.targets or (list(TARGET_TASKS) if args.algorithm == "td3" else DQN_TARGETS)
    compare(
        args.algorithm,
        targets,
        args.methods,
        args.seeds,
        settings,
        args.sources,
        args.out,
        args.jobs,
        args.sk_episodes,
        args.context_steps,
        args.backend,
        args.address,
    )
    return 0


def run_report(args: argparse.Namespace) -> int:
    check_input_dir(args.out, "--out")
    write_report(args.out, args.algorithm)
    return 0


def run_all(args: argparse.Namespace) -> int:
    """Sources (trained only where missing), then the TD3 and DQN comparisons and their reports."""
    quick = QUICK if args.quick else None
    sources_root = args.sources or (args.out / "sources" if quick else DEFAULT_SOURCES)
    check_output_dir(args.out, "--out", force=True)  # an existing folder is resumed
    check_output_dir(sources_root, "--sources", force=True)  # missing sources are trained into it
    if args.force:
        prepare_output_dir(args.out, force=True)
    args.out.mkdir(parents=True, exist_ok=True)
    command = cli_common.command_line()
    for algorithm in ("td3", "dqn"):
        missing = [n for n in SOURCE_TASKS if not (sources_root / algorithm / n / cli_common.CARD_FILE).is_file()]
        steps = quick["source_steps"] if quick else DEFAULT_STEPS[algorithm]
        settings = SourceSettings(
            algorithm=algorithm,
            timesteps=steps,
            seed=0,  # type: ignore[arg-type]
            **(
                {"transition_steps": quick["transition_steps"], "eval_episodes": 2, "learning_starts": 500}
                if quick
                else {}
            ),
        )
        jobs = [(n, settings, sources_root / algorithm / n, command) for n in missing]
        cli_common.run_jobs(_train_one, jobs, args.jobs, args.backend, args.address)
    seeds = quick["seeds"] if quick else args.seeds
    sk_episodes = quick["sk_episodes"] if quick else 20
    for algorithm, targets in (
        ("td3", quick["targets"] if quick else list(TARGET_TASKS)),
        ("dqn", quick["dqn_targets"] if quick else DQN_TARGETS),
    ):
        adapt = QUICK_ADAPT if quick else AdaptSettings(timesteps=DEFAULT_ADAPT_STEPS[algorithm])
        compare(
            algorithm,
            targets,
            list(METHODS),
            seeds,
            adapt,
            sources_root,
            args.out,
            args.jobs,
            sk_episodes,
            CONTEXT_STEPS,
            args.backend,
            args.address,
        )
    return 0


def _add_jobs(parser: argparse.ArgumentParser, what: str, default: int = 1) -> None:
    """--jobs (how many of `what` run in parallel, one process each) and runkit.sweep's --backend / --address."""
    cli.add_jobs(parser, what, default)
    add_backend_arguments(parser)


def _add_algorithm(parser: argparse.ArgumentParser, text: str) -> None:
    """--algorithm: td3 (the continuous lander) or dqn (the discrete one)."""
    parser.add_argument("--algorithm", choices=["td3", "dqn"], default="td3", help=text)


def _add_reduction(parser: argparse.ArgumentParser) -> None:
    """--reduction, eq. 3's reduction of the prediction errors over samples."""
    parser.add_argument("--reduction", choices=list(REDUCTIONS), default=REDUCTION,
                        help="eq. 3's reduction over samples (carol.prediction_errors)")  # fmt: skip


def _add_common(p: argparse.ArgumentParser, *, out: bool = True) -> None:
    """--sources and --algorithm of a study of the sources, and its results folder --out."""
    cli.add_folder(p, "--sources", DEFAULT_SOURCES, SOURCES_HELP)
    _add_algorithm(p, "td3: Algorithm 3 on the continuous lander; dqn: Algorithm 2 on the discrete one")
    if out:
        cli.add_folder(p, "--out", DEFAULT_OUT, OUT_HELP)


def build_parser() -> argparse.ArgumentParser:
    parser, sub = cli.experiment_parser("lunarlander", DESCRIPTION, _Parser)

    src = sub.add_parser("sources", help="train source policies + transition models (T1..T4)")
    _add_algorithm(src, "td3: continuous lander (Algorithm 3 sources); dqn: discrete lander (Algorithm 2)")
    cli.add_tasks(src, "--tasks", sorted(SOURCE_TASKS), "source tasks to train (default all four)")
    src.add_argument(
        "--recipe",
        choices=["paper", "zoo", "zoo-early"],
        default="paper",
        help="hyperparameters: paper (AdamW, lr 4e-4, the paper's network), zoo (RL Baselines3 "
        "Zoo's tuned ones, experiments.lunarlander.sources.ZOO_RECIPES) or zoo-early (DQN "
        "only: an earlier zoo entry, ZOO_EARLY_RECIPES)",
    )
    cli.add_switch(src, "--paper-net", "the paper's {96, 192, 96} network with any recipe")
    cli.add_discount(src, None, "discount factor in [0, 1), replacing the recipe's (default: the recipe's; paper and "
                 "zoo TD3 0.98, zoo DQN 0.99)")  # fmt: skip
    cli.add_switch(src, "--keep-best", "ship the learning curve's best point (solved fraction, then mean return over "
               "its --curve-episodes, reset seeds 50000..) instead of the last model; the card still evaluates "
               "on other seeds (10000..)")  # fmt: skip
    cli.add_count(src, "--curve-episodes", SourceSettings.curve_episodes,
              "deterministic episodes per learning-curve point, every 25000 env steps")  # fmt: skip
    cli.add_count(src, "--timesteps", None, f"env steps per source (default: paper td3 {DEFAULT_STEPS['td3']}, dqn "
              f"{DEFAULT_STEPS['dqn']}; zoo td3 300000, dqn 150000)")  # fmt: skip
    cli.add_count(src, "--transition-steps", None, "env steps of data for each transition model (default 20000)")
    cli.add_seed(src, 0, "seed of the SB3 model, exploration and data")
    _add_jobs(src, "sources trained")
    cli.add_folder(src, "--out", DEFAULT_SOURCES, "root folder; each source goes to OUT/ALGORITHM/TASK "
               "(default policies/lunarlander)")  # fmt: skip
    cli.add_switch(src, "--force", "overwrite sources that already exist")
    src.set_defaults(run=run_sources)

    trn = sub.add_parser("transitions", help="refit the transition models of trained sources")
    cli.add_folder(trn, "--sources", DEFAULT_SOURCES, SOURCES_HELP)
    _add_algorithm(trn, "which sources")
    cli.add_tasks(trn, "--tasks", sorted(SOURCE_TASKS), "sources to refit (default all four)")
    _add_jobs(trn, "sources refit")
    trn.set_defaults(run=run_transitions)

    wts = sub.add_parser("weights", help="print the context weights of every target next to Table III")
    _add_common(wts, out=False)
    cli.add_targets(wts, target_argument, f"{TARGETS_HELP}; default a..j")
    cli.add_count(wts, "--context-steps", CONTEXT_STEPS, "random-action env steps of context per target")
    wts.add_argument("--temperature", type=positive_float, default=None,
                     help="softmax temperature (eq. 4); default the family's calibrated value "
                     f"({', '.join(f'{a} {t:g}' for a, t in TEMPERATURES.items())})")  # fmt: skip
    _add_reduction(wts)
    cli.add_seed(wts, 0, "first context seed")
    cli.add_count(wts, "--context-seeds", 1,
              "context seeds SEED..SEED+N-1; with N > 1 also each weight's interval over them")  # fmt: skip
    cli.add_json(wts, "the table")
    wts.set_defaults(run=run_weights)

    cal = sub.add_parser("calibrate", help="choose eq. 4's temperature on held-out calibration tasks")
    _add_common(cal, out=False)
    cli.add_count(cal, "--context-steps", CONTEXT_STEPS, "random-action env steps of context per task and seed")
    _add_reduction(cal)
    cli.add_count(cal, "--context-seeds", 10, "context seeds 0..N-1 per task")
    cli.add_json(cal, "the errors and the choice")
    cal.set_defaults(run=run_calibrate)

    skm = sub.add_parser("sk", help="the SK matrix: each source applied directly to each target")
    _add_common(skm, out=False)
    cli.add_targets(skm, target_argument, f"{TARGETS_HELP}; default a..j")
    cli.add_count(skm, "--episodes", 100, "deterministic 1000-step episodes per cell")
    cli.add_seed(skm, SK_SEED,
                 "reset seed of the first episode (seed, seed + 1, ... on every target, for every source)")  # fmt: skip
    _add_jobs(skm, "sources evaluated")
    cli.add_json(skm, "the matrix")
    skm.set_defaults(run=run_sk)

    cmp_ = sub.add_parser("compare", help="adaptation comparison CARoL / CARoL+ / PD / LfS / SK on targets")
    _add_common(cmp_)
    cli.add_targets(cmp_, target_argument, f"{TARGETS_HELP}; default: all ten for td3, {' '.join(DQN_TARGETS)} for dqn")
    cmp_.add_argument("--methods", nargs="+", choices=list(METHODS), default=list(METHODS))
    cmp_.add_argument("--seeds", nargs="+", type=nonnegative_int, default=[0, 1, 2], help="seeds per (target, method)")
    cli.add_count(cmp_, "--timesteps", None, f"env steps per run (default td3 {DEFAULT_ADAPT_STEPS['td3']}, dqn "
              f"{DEFAULT_ADAPT_STEPS['dqn']})")  # fmt: skip
    add_field_flags(cmp_, AdaptSettings(), ADAPT_FLAGS)
    cli.add_count(cmp_, "--sk-episodes", 20, "episodes per source in the SK table")
    cli.add_count(cmp_, "--context-steps", CONTEXT_STEPS, "random-action env steps of context per target")
    _add_jobs(cmp_, "runs")
    cli.add_switch(cmp_, "--force", "delete the results folder first (no resume)")
    cmp_.set_defaults(run=run_compare)

    onl = sub.add_parser("online", help="online weights vs weights fixed early, gravity or wind changed mid-episode")
    cli.add_folder(onl, "--sources", DEFAULT_SOURCES,
               "root of the TD3 sources (SOURCES/td3/T1..T4; default policies/lunarlander)")  # fmt: skip
    onl.add_argument("--scenarios", nargs="+", choices=["gravity", "wind"], default=["gravity", "wind"],
                     help="gravity: T1 -> T2 (-5 -> -10 m/s^2); wind: T2 -> T4 (0 -> 10)")  # fmt: skip
    cli.add_count(onl, "--episodes", 100, "paired episodes per method and scenario")
    cli.add_count(onl, "--switch-step", 60, "step at which the task changes")
    onl.add_argument("--temperature", type=positive_float, default=0.1, help="eq. 4 temperature (normalised errors)")
    onl.add_argument("--half-life", type=positive_float, default=10.0, help="online weights' half-life, steps")
    cli.add_json(onl, "the report")
    onl.set_defaults(run=run_online)

    rep = sub.add_parser("report", help="rebuild summary tables and curves from finished runs")
    _add_algorithm(rep, "which comparison")
    cli.add_folder(rep, "--out", DEFAULT_OUT, OUT_HELP)
    rep.set_defaults(run=run_report)

    all_ = sub.add_parser("all", help="the whole reproduction: sources if missing, both comparisons, reports")
    cli.add_switch(all_, "--quick", "smoke test: tiny sources in OUT/sources, 2 targets, 1 seed (a few minutes)")
    cli.add_folder(all_, "--sources", None,
                   "root of the sources (default policies/lunarlander; with --quick OUT/sources)")  # fmt: skip
    all_.add_argument("--seeds", nargs="+", type=nonnegative_int, default=[0, 1, 2], help="seeds per (target, method)")
    _add_jobs(all_, "runs", default=2)
    cli.add_folder(all_, "--out", DEFAULT_OUT, OUT_HELP)
    cli.add_switch(all_, "--force", "delete the results folder first (no resume)")
    all_.set_defaults(run=run_all)
    return parser
