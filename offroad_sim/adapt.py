"""Adapt the shipped sources to a held-out terrain with CARoL and compare against the baselines.

    python -m offroad_sim.adapt --target rock [--sources policies/concrete policies/grass] [--seeds 0 1 2]

Pipeline per seed (see offroad_sim.adaptation): context trials with the explorer -> similarity weights
-> CARoL (Algorithm 1), CARoL+ (PPO loss added), PD (equal weights) and LfS (no knowledge), all on the
same budget (10 iterations x 8 episodes by default) -> evaluation of every method and each source (SK)
on the same held-out episodes. The run folder receives config.json, weights.json, results.json,
episodes.csv, summary.md, curves.png and models/<method>-seed<k>.zip.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from offroad_sim.adaptation import AdaptConfig
from offroad_sim.constants import POLICIES_DIR
from offroad_sim.runinfo import (
    UsageError,
    check_rerun_target,
    fail,
    git_commit,
    prepare_output_dir,
    versions,
    write_json,
)
from terrains import PRESETS

DEFAULT_SOURCES = (POLICIES_DIR / "concrete", POLICIES_DIR / "grass")


def build_parser() -> argparse.ArgumentParser:
    d = AdaptConfig()
    p = argparse.ArgumentParser(
        prog="python -m offroad_sim.adapt", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--target", default=d.target, help=f"target terrain preset ({', '.join(PRESETS)}); default rock")
    p.add_argument(
        "--sources",
        nargs="+",
        type=Path,
        default=list(DEFAULT_SOURCES),
        help="source folders (model.zip + transition.pt); default the shipped concrete and grass",
    )
    p.add_argument("--friction", type=float, default=None, help="override the target's friction, in (0, 2]")
    p.add_argument(
        "--explorer",
        choices=("scripted", "random", "policy"),
        default=d.explorer,
        help="who drives the context trials: scripted driver + noise (the paper's manual driving), "
        "uniform random actions, or the first source's policy + noise",
    )
    p.add_argument("--explorer-noise", type=float, default=d.explorer_noise, help="std of the explorer's action noise")
    p.add_argument("--context-trials", type=int, default=d.context_trials, help="target episodes for the weights")
    p.add_argument(
        "--reduction",
        choices=("mean", "sum"),
        default=d.reduction,
        help="eq. 3 over samples: mean (default) or sum (as written in the paper)",
    )
    p.add_argument("--space", choices=("normalized", "raw"), default=d.space, help="error space of eq. 3")
    p.add_argument("--temperature", type=float, default=d.temperature, help="softmax temperature of eq. 4")
    p.add_argument("--iterations", type=int, default=d.iterations, help="adaptation iterations (paper: 10)")
    p.add_argument(
        "--episodes-per-iteration",
        type=int,
        default=d.episodes_per_iteration,
        help="on-policy episodes per iteration (paper: 8)",
    )
    p.add_argument(
        "--divergence",
        choices=("kl", "softmax"),
        default=d.divergence,
        help="D in eq. 5: exact Gaussian KL (default) or the paper's eq. 6 softmax form",
    )
    p.add_argument("--no-plus", action="store_true", help="skip CARoL+ (CARoL with the PPO loss added)")
    p.add_argument("--lfs-multiplier", type=int, default=0, help="also run LfS with this many times the budget")
    p.add_argument("--eval-episodes", type=int, default=d.eval_episodes, help="evaluation episodes per method")
    p.add_argument("--seeds", type=int, nargs="+", default=[0], help="repeat the whole pipeline for these seeds")
    p.add_argument("--out", type=Path, default=None, help="run folder (default runs/adapt-<target>)")
    p.add_argument("--force", action="store_true", help="overwrite an existing run folder")
    p.add_argument(
        "--rerun",
        default=None,
        metavar="PATH.rrd|spawn",
        help="record the weights, the adaptation curves and one evaluation episode per method to a "
        "Rerun .rrd ('spawn' opens a viewer when a display exists); see docs/viz.md",
    )
    p.add_argument("--no-progress", action="store_true", help="disable progress bars")
    return p


def config_from_args(args: argparse.Namespace) -> AdaptConfig:
    """Validate the arguments (UsageError on bad input) and build the config."""
    if args.target not in PRESETS:
        raise UsageError(f"unknown target {args.target!r}; choose one of: {', '.join(PRESETS)}")
    if args.friction is not None and not 0 < args.friction <= 2:
        raise UsageError(f"--friction must lie in (0, 2], got {args.friction}")
    for flag in ("context_trials", "iterations", "episodes_per_iteration", "eval_episodes"):
        if getattr(args, flag) <= 0:
            raise UsageError(f"--{flag.replace('_', '-')} must be positive, got {getattr(args, flag)}")
    if args.temperature <= 0 or args.explorer_noise < 0 or args.lfs_multiplier < 0:
        raise UsageError("--temperature must be positive; --explorer-noise and --lfs-multiplier non-negative")
    if len(args.sources) < 1:
        raise UsageError("give at least one source")
    check_rerun_target(args.rerun)
    for source in args.sources:
        if not (source / "model.zip").is_file():
            raise UsageError(f"source {source} has no model.zip (train and export one: see README)")
        if not (source / "transition.pt").is_file():
            raise UsageError(f"source {source} has no transition.pt (python -m offroad_sim.context fit)")
    return AdaptConfig(
        target=args.target,
        friction=args.friction,
        explorer=args.explorer,
        explorer_noise=args.explorer_noise,
        context_trials=args.context_trials,
        reduction=args.reduction,
        space=args.space,
        temperature=args.temperature,
        iterations=args.iterations,
        episodes_per_iteration=args.episodes_per_iteration,
        divergence=args.divergence,
        plus=not args.no_plus,
        lfs_multiplier=args.lfs_multiplier,
        eval_episodes=args.eval_episodes,
    )


def load_sources(paths: list[Path]):
    """Load and check the sources against the env's spaces (UsageError on any problem)."""
    from carol import (
        SourceLoadError,
        SpaceMismatchError,
        TransitionModelLoadError,
        check_sources,
        load_source,
    )
    from offroad_sim.env import OffroadNavEnv

    try:
        sources = [load_source(p) for p in paths]
        env = OffroadNavEnv(terrain="grass")
        check_sources(sources, env.observation_space, env.action_space)
    except (FileNotFoundError, SourceLoadError, SpaceMismatchError, TransitionModelLoadError) as err:
        raise UsageError(str(err)) from None
    dims = {tuple(s.transition_model.target_dims) for s in sources}
    if len(dims) != 1:
        raise UsageError(f"the sources' transition models predict different state dims: {sorted(dims)}")
    return sources


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        cfg = config_from_args(args)
        out = args.out or Path("runs") / f"adapt-{cfg.target}"
        sources = load_sources(args.sources)
        prepare_output_dir(out, args.force)
    except UsageError as err:
        fail(str(err))
    import torch

    from offroad_sim.adaptation import run_pipeline
    from offroad_sim.report import comparison_table, plot_curves, weights_table, write_episodes_csv

    torch.set_num_threads(1)
    started = time.perf_counter()
    names = [s.name for s in sources]
    write_json(
        out / "config.json",
        {
            "command": "python -m offroad_sim.adapt " + " ".join(sys.argv[1:]),
            "config": dataclasses.asdict(cfg),
            "sources": [str(p) for p in args.sources],
            "seeds": args.seeds,
            "versions": versions(),
            "git_commit": git_commit(),
        },
    )
    runs = []
    (out / "models").mkdir()
    recorder = None
    if args.rerun is not None:
        from offroad_sim.viz import EpisodeRecorder

        recorder = EpisodeRecorder(args.rerun, name=f"adapt-{cfg.target}")
    try:
        for seed in args.seeds:
            run = run_pipeline(cfg, sources, seed, progress=not args.no_progress, recorder=recorder)
            print(
                f"seed {seed}: weights " + ", ".join(f"{n} {w:.3f}" for n, w in zip(names, run["weights"], strict=True))
            )
            for name, model in run["models"].items():
                model.save(out / "models" / f"{name.replace(' ', '_').replace('+', 'plus')}-seed{seed}.zip")
            runs.append(run)
    except BaseException:
        if recorder is not None:
            recorder.close()  # keep a readable .rrd (footer) when the run fails or is interrupted
        raise
    wall = time.perf_counter() - started

    write_json(
        out / "weights.json",
        [
            {
                "seed": r["seed"],
                "sources": names,
                "errors": r["errors"],
                "weights": r["weights"],
                "context_transitions": r["context_transitions"],
            }
            for r in runs
        ],
    )
    write_episodes_csv(out / "episodes.csv", runs)
    write_json(
        out / "results.json",
        [{"seed": r["seed"], "summary": r["summary"], "curves": r["curves"], "timings": r["timings"]} for r in runs]
        + [{"wall_time_s": wall}],
    )
    title = f"CARoL on held-out {cfg.target}: {cfg.iterations} iterations x {cfg.episodes_per_iteration} episodes"
    plot_curves(out / "curves.png", runs, title)
    summary = (
        f"# {title}\n\nCommand: `python -m offroad_sim.adapt {' '.join(sys.argv[1:])}`\n\n"
        f"Seeds: {args.seeds}; {cfg.eval_episodes} evaluation episodes per method and seed; "
        f"wall time {wall:.0f} s.\n\n## Similarity weights\n\n{weights_table(names, runs)}\n\n"
        f"## Held-out evaluation\n\n{comparison_table(runs)}\n"
    )
    (out / "summary.md").write_text(summary)
    if recorder is not None:
        recorder.log_table(summary)
        recorder.close()
        print(f"recording: {recorder.path} (open with `rerun {recorder.path}`)")
    print(summary)
    print(f"run folder: {out}")


if __name__ == "__main__":
    main()
