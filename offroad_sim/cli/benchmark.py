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
paper's friction U[0.57, 0.73], 10 pipeline seeds), rock-0.45 and rock-0.85 (5 each).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
import time
from pathlib import Path
from typing import Any

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.cli.common import (
    FRICTION,
    ContextBudget,
    add_context_budget_arguments,
    add_sweep_arguments,
    check_context_budget,
    check_source_folders,
)
from offroad_sim.constants import POLICIES_DIR
from runkit.cli import ArgumentParser, check_output_file, nonnegative_int, positive_int
from runkit.errors import UsageError, fail
from runkit.provenance import git_commit, repo_relative, source_digests, versions
from runkit.runs import write_json

DEFAULT_SOURCES = (POLICIES_DIR / "concrete", POLICIES_DIR / "grass")
PREMISE_TERRAINS = ("concrete", "grass", "rock")
CONTEXT_FRICTIONS = (0.45, 0.55, 0.65, 0.75, 0.85)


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
            "--sources", nargs="+", type=Path, default=list(DEFAULT_SOURCES), help="source folders (default: shipped)"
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


SOURCES_RECORD = "sources.json"
"""The file in a benchmark folder that names the sources its results were made with (sha256 of their files)."""


def check_sources_record(out: Path, sources: list[Path], write: bool) -> None:
    """Refuse a benchmark folder whose results were made with other sources: every unit file is skipped on a
    rerun, so results of retrained sources would be mixed with stale ones. `out`/SOURCES_RECORD names the
    sources; a folder with results but no record is refused too. `write`: record the sources in a new folder."""
    record = out / SOURCES_RECORD
    digests = source_digests(sources)
    if record.is_file():
        try:
            made_with = json.loads(record.read_text())
        except ValueError:
            raise UsageError(f"{record} is not JSON; pass another --out") from None
        if made_with != digests:
            differ = sorted(set(made_with) ^ set(digests) | {n for n in digests if made_with.get(n) != digests[n]})
            raise UsageError(f"{out} holds results made with other sources (differing: {', '.join(differ)}; "
                             f"see {record}); pass another --out")  # fmt: skip
        return
    if out.is_dir() and any(out.rglob("*.json")):
        raise UsageError(f"{out} holds results without {SOURCES_RECORD} (which sources made them is unknown); "
                         "pass another --out")  # fmt: skip
    if write:
        out.mkdir(parents=True, exist_ok=True)
        write_json(record, digests)


def provenance(sources: list[Path]) -> dict[str, Any]:
    return {
        "command": "python -m offroad_sim.benchmark " + " ".join(sys.argv[1:]),
        "sources": [repo_relative(s) for s in sources],
        "versions": versions(),
        "git_commit": git_commit(),
    }


# ------------------------------------------------------------------------------------------------- units
def _worker_setup() -> None:
    import torch

    torch.set_num_threads(1)


def premise_unit(task: tuple[str, str, int, str]) -> str:
    """One source on one preset: `episodes` deterministic episodes, reset seeds seeds.CARD_EVAL + i."""
    folder, terrain, episodes, path = task
    _worker_setup()
    from offroad_sim import seeds
    from offroad_sim.env import OffroadNavEnv
    from offroad_sim.episodes import deterministic_policy, run_episode, summarise
    from offroad_sim.sources.loading import load_sources

    source = load_sources([(Path(folder) / "model.zip", None)])[0]
    env = OffroadNavEnv(terrain=terrain)
    act = deterministic_policy(source.model)
    started = time.perf_counter()
    results = [run_episode(env, act, seeds.CARD_EVAL + i) for i in range(episodes)]
    write_json(Path(path), {"source": repo_relative(folder), "terrain": terrain, "summary": summarise(results),
                            "episodes": [r.to_dict() for r in results],
                            "time_s": time.perf_counter() - started})  # fmt: skip
    return path


def context_unit(task: tuple[list[str], str, float | None, int, ContextBudget, str]) -> str:
    """One context seed on one target: the weights (offroad_sim.adaptation.context.measure_context) with the
    budget (first batch, cap, width)."""
    folders, terrain, friction, seed, (trials, max_trials, width), path = task
    _worker_setup()
    from offroad_sim.adaptation.config import AdaptConfig
    from offroad_sim.adaptation.context import measure_context
    from offroad_sim.sources.context_data import context_explorer
    from offroad_sim.sources.loading import load_sources, source_friction

    cfg = AdaptConfig()
    sources = load_sources([Path(f) for f in folders])
    frictions = [source_friction(Path(f)) for f in folders]
    started = time.perf_counter()
    found = measure_context(sources, terrain, friction, context_explorer(seed, cfg.explorer_noise), trials, seed,
                            max_trials=max_trials, width=width, reduction=cfg.reduction, space=cfg.space,
                            temperature=cfg.temperature, progress=False)  # fmt: skip
    write_json(Path(path), {"terrain": terrain, "friction": friction, "seed": seed,
                            "sources": [s.name for s in sources],
                            "source_frictions": frictions, "target_dims": len(sources[0].transition_model.target_dims),
                            "budget": {"trials": trials, "max_trials": max_trials, "width": width},
                            **found.to_dict(), "time_s": time.perf_counter() - started})  # fmt: skip
    return path


def pipeline_unit(task: tuple[list[str], str, int, str, bool]) -> str:
    """Every unit of one pipeline seed on one target (those already in its parts/ are skipped); without
    `long_baseline`, all but LfS with the long budget."""
    folders, target_name, seed, out, long_baseline = task
    _worker_setup()
    from offroad_sim.adaptation.methods import friction_linear_for
    from offroad_sim.adaptation.pipeline import PartStore, run_pipeline
    from offroad_sim.adaptation.protocol import TARGETS, target_config, target_folder
    from offroad_sim.sources.loading import load_sources

    target = TARGETS[target_name]
    cfg = target_config(target, long_baseline)
    paths = [Path(f) for f in folders]
    sources = load_sources(paths)
    folder = target_folder(Path(out), target)
    run_pipeline(cfg, sources, seed, PartStore(folder / "parts"), folder / "models", False, None,
                 friction_linear_for(cfg, paths))  # fmt: skip
    return f"{target_name} seed {seed}"


# ------------------------------------------------------------------------------------------------- commands
def run_units(function, tasks: list, workers: int, what: str, backend: str, address: str | None) -> None:
    from tqdm import tqdm

    from runkit.sweep import run_tasks

    started = time.perf_counter()
    with tqdm(total=len(tasks), desc=what) as bar:
        run_tasks(function, tasks, workers, on_done=lambda i, r: bar.update(1), backend=backend, address=address)
    print(f"{what}: {len(tasks)} units in {time.perf_counter() - started:.0f} s")


def cmd_premise(args: argparse.Namespace) -> None:
    folder = args.out / "premise"
    tasks = [(str(s), t, args.episodes, str(folder / f"{s.name}-{t}-{args.episodes}.json"))
             for s in args.sources for t in PREMISE_TERRAINS]  # fmt: skip
    todo = [t for t in tasks if not Path(t[3]).is_file()]
    run_units(premise_unit, todo, args.workers, "premise", args.backend, args.address)
    from carol import bootstrap_mean
    from offroad_sim.episodes import wilson_interval

    print("| source | preset | success [95% CI] | abs roll + abs pitch deg [95% CI] | outcomes |")
    print("|---|---|---|---|---|")
    for _, terrain, _, path in tasks:
        data = json.loads(Path(path).read_text())
        eps = data["episodes"]
        wins = sum(e["success"] for e in eps)
        low, high = wilson_interval(wins, len(eps))
        tilt = bootstrap_mean([e["mean_abs_roll"] + e["mean_abs_pitch"] for e in eps])
        print(f"| {Path(data['source']).name} | {terrain} | {wins / len(eps):.3f} [{low:.3f}, {high:.3f}] | "
              f"{tilt.mean:.2f} [{tilt.low:.2f}, {tilt.high:.2f}] | {data['summary']['outcomes']} |")  # fmt: skip


def context_file_stem(label: str, seed: int, trials: int, max_trials: int, width: float) -> str:
    """A context unit's file name: `<label>-seed<k>-trials<n>` for a fixed budget, else with the cap and width."""
    budget = f"trials{trials}" if max_trials == trials else f"trials{trials}to{max_trials}-width{width}"
    return f"{label}-seed{seed}-{budget}"


def cmd_context(args: argparse.Namespace) -> None:
    folder = args.out / "context"
    budget = (args.trials, args.max_trials, args.width)
    targets = [("rock", f) for f in args.frictions] + [("rock", None), ("concrete", None), ("grass", None)]
    tasks = []
    for terrain, friction in targets:
        label = f"{terrain}-{'preset' if friction is None else friction}"
        for seed in args.seeds:
            path = folder / f"{context_file_stem(label, seed, *budget)}.json"
            tasks.append(([str(s) for s in args.sources], terrain, friction, seed, budget, str(path)))
    todo = [t for t in tasks if not Path(t[5]).is_file()]
    run_units(context_unit, todo, args.workers, "context", args.backend, args.address)
    from offroad_sim.adaptation.context_study import context_summary

    print(context_summary([json.loads(Path(t[5]).read_text()) for t in tasks]))


def check_protocol(folder: Path, config: AdaptConfig) -> None:
    """Refuse (UsageError) a target folder whose recorded settings (its config.json, written by the first `run`)
    differ from `config`: its parts were made under another protocol, and mixing them would be silent."""
    path = folder / "config.json"
    if not path.is_file():
        return
    recorded = json.loads(path.read_text()).get("config", {})
    wanted = json.loads(json.dumps(dataclasses.asdict(config)))
    changed = [f"{key} {recorded.get(key)!r} (now {value!r})" for key, value in wanted.items()
               if recorded.get(key) != value]  # fmt: skip
    if changed:
        raise UsageError(f"{folder} was made with other settings: {', '.join(changed)}; use another --out")


def cmd_run(args: argparse.Namespace) -> None:
    from offroad_sim.adaptation.protocol import TARGETS, target_config, target_folder

    for name in args.targets:  # before any work
        check_protocol(target_folder(args.out, TARGETS[name]), target_config(TARGETS[name]))
    per_target = []
    for name in args.targets:
        target = TARGETS[name]
        folder = target_folder(args.out, target)
        config = folder / "config.json"
        if not config.is_file():
            write_json(config, {**provenance(args.sources), "target": dataclasses.asdict(target),
                                "config": dataclasses.asdict(target_config(target))})  # fmt: skip
        seeds = args.seeds if args.seeds is not None else target.seeds
        per_target.append([([str(s) for s in args.sources], name, seed, str(args.out)) for seed in seeds])
    # Seed k of every target before seed k + 1 of any: a sweep that stops early has seeds on every target.
    tasks = [t for rank in itertools.zip_longest(*per_target) for t in rank if t is not None]
    # Every seed of every target without the long LfS baseline first, then the long baselines: a sweep that
    # stops early has the whole table but one column.
    for long_baseline in (False, True):
        what = "adaptation (long LfS)" if long_baseline else "adaptation"
        run_units(pipeline_unit, [(*t, long_baseline) for t in tasks], args.workers, what, args.backend, args.address)


def cmd_report(args: argparse.Namespace) -> None:
    for path in (args.markdown, args.json):
        if path is not None:
            check_output_file(path, "--markdown" if path is args.markdown else "--json", args.force)
    from offroad_sim.adaptation.claims import markdown, target_report
    from offroad_sim.adaptation.methods import friction_linear_for
    from offroad_sim.adaptation.protocol import TARGETS, target_config, target_folder
    from offroad_sim.sources.loading import load_sources

    sources = load_sources(args.sources)
    names = [s.name for s in sources]
    reports, text = {}, ["# Off-road benchmark: CARoL on the held-out rock targets", ""]
    for name, target in TARGETS.items():
        if name not in args.targets:
            continue
        folder = target_folder(args.out, target)
        cfg = target_config(target)
        check_protocol(folder, cfg)
        weights = friction_linear_for(cfg, args.sources)
        seeds = args.seeds or target.seeds
        text += [f"## {name}: {target.description}", ""]
        runs, missing = read_runs(cfg, sources, seeds, folder, weights)
        short = dataclasses.replace(cfg, lfs_multiplier=0)
        if missing and len(shorter := read_runs(short, sources, seeds, folder, weights)[0]) > len(runs):
            runs, missing = shorter, [s for s in seeds if s not in {r.seed for r in shorter}]
            text += [f"LfS x{cfg.lfs_multiplier} is not finished on every seed: the table leaves it out.", ""]
        if not runs:
            again = f"--targets {name}" + (" --seeds " + " ".join(map(str, args.seeds)) if args.seeds else "")
            text += [f"No finished seed yet (run: python -m offroad_sim.benchmark run {again}).", ""]
            continue
        reports[name] = {**target_report(runs), "unfinished_seeds": missing}
        text += [markdown(reports[name], names), ""]
        if missing:
            text += [f"Unfinished seeds (not in the table): {missing}.", ""]
    body = "\n".join(text)
    print(body)
    if args.markdown is not None:
        args.markdown.write_text(body + "\n")
    if args.json is not None:
        write_json(args.json, {**provenance(args.sources), "targets": reports})


def read_runs(cfg, sources, seeds, folder: Path, friction_linear) -> tuple[list, list[int]]:
    """The SeedResults of the seeds whose every unit of `cfg` is in `folder`/parts, and the seeds that are not
    (`friction_linear`: the weights of methods.FRICTION_LINEAR)."""
    from offroad_sim.adaptation.pipeline import MissingPart, PartStore, run_pipeline

    runs, missing = [], []
    for seed in seeds:
        try:
            runs.append(run_pipeline(cfg, sources, seed, PartStore(folder / "parts", read_only=True),
                                     folder / "models", False, None, friction_linear))  # fmt: skip
        except MissingPart:
            missing.append(seed)
    return runs, missing


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    try:
        check_source_folders(args.sources)
        if args.command == "context":
            check_context_budget(args)
        check_sources_record(args.out, args.sources, write=args.command != "report")
        {"premise": cmd_premise, "context": cmd_context, "run": cmd_run, "report": cmd_report}[args.command](args)
    except UsageError as err:
        fail(str(err))


if __name__ == "__main__":
    main()
