"""The off-road benchmark where context decides (`python -m offroad_sim.benchmark`): premise, context study,
held-out adaptation on the rock targets, report.

    from offroad_sim.adaptation.benchmark import premise, report, run_protocol

    print(premise(Path("runs/benchmark"), episodes=20))
    run_protocol(Path("runs/benchmark"), targets=["rock-field"], seeds=[0])
    markdown, numbers = report(Path("runs/benchmark"), targets=["rock-field"], seeds=[0])

Every unit of work (one source on one preset, one context seed on one target, one pipeline seed's unit on one
target) writes its own JSON file under the benchmark folder when it ends, atomically; running a command again
skips the finished units, so a stopped sweep continues where it stopped.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.adaptation.run import DEFAULT_SOURCES
from runkit.errors import UsageError
from runkit.provenance import git_commit, repo_relative, source_digests, versions
from runkit.runs import write_json

ContextBudget = tuple[int, int, float]
"""A context budget as the units carry it: first batch of trials, cap, width (AdaptConfig's context_*)."""
DEFAULT_BUDGET: ContextBudget = (AdaptConfig().context_trials, AdaptConfig().context_max_trials,
                                 AdaptConfig().context_width)  # fmt: skip
PREMISE_TERRAINS = ("concrete", "grass", "rock")
CONTEXT_FRICTIONS = (0.45, 0.55, 0.65, 0.75, 0.85)


SOURCES_RECORD = "sources.json"
"""The file in a benchmark folder that names the sources its results were made with (sha256 of their files)."""


def check_sources_record(out: Path, sources: Sequence[Path], write: bool) -> None:
    """Refuse a benchmark folder whose results were made with other sources: every unit file is skipped on a
    rerun, so results of retrained sources would be mixed with stale ones. `out`/SOURCES_RECORD names the
    sources; a folder with results but no record is refused too. `write`: record the sources in a new folder."""
    record = out / SOURCES_RECORD
    digests = source_digests(list(sources))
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


def provenance(sources: Sequence[Path]) -> dict[str, Any]:
    """What a benchmark file records of how it was made: the command line, the sources, versions, commit."""
    return {
        "command": "python -m offroad_sim.benchmark " + " ".join(sys.argv[1:]),
        "sources": [repo_relative(s) for s in sources],
        "versions": versions(),
        "git_commit": git_commit(),
    }


# ------------------------------------------------------------------------------------------------- units
def _worker_setup() -> None:
    """One torch thread per worker process (the units run side by side)."""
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
    """Run `tasks` with runkit.sweep.run_tasks under a progress bar named `what`; print how long they took."""
    from tqdm import tqdm

    from runkit.sweep import run_tasks

    started = time.perf_counter()
    with tqdm(total=len(tasks), desc=what) as bar:
        run_tasks(function, tasks, workers, on_done=lambda i, r: bar.update(1), backend=backend, address=address)
    print(f"{what}: {len(tasks)} units in {time.perf_counter() - started:.0f} s")


def premise(out: Path, sources: Sequence[Path] = DEFAULT_SOURCES, episodes: int = 200, workers: int = 1,
            backend: str = "local", address: str | None = None) -> str:  # fmt: skip
    """Each source on every preset (the units not yet in out/premise run); returns the Markdown table."""
    folder = out / "premise"
    tasks = [(str(s), t, episodes, str(folder / f"{s.name}-{t}-{episodes}.json"))
             for s in sources for t in PREMISE_TERRAINS]  # fmt: skip
    todo = [t for t in tasks if not Path(t[3]).is_file()]
    run_units(premise_unit, todo, workers, "premise", backend, address)
    from carol import bootstrap_mean
    from offroad_sim.episodes import wilson_interval

    lines = ["| source | preset | success [95% CI] | abs roll + abs pitch deg [95% CI] | outcomes |",
             "|---|---|---|---|---|"]
    for _, terrain, _, path in tasks:
        data = json.loads(Path(path).read_text())
        eps = data["episodes"]
        wins = sum(e["success"] for e in eps)
        low, high = wilson_interval(wins, len(eps))
        tilt = bootstrap_mean([e["mean_abs_roll"] + e["mean_abs_pitch"] for e in eps])
        lines.append(f"| {Path(data['source']).name} | {terrain} | {wins / len(eps):.3f} [{low:.3f}, {high:.3f}] | "
                     f"{tilt.mean:.2f} [{tilt.low:.2f}, {tilt.high:.2f}] | {data['summary']['outcomes']} |")
    return "\n".join(lines)  # fmt: skip


def context_file_stem(label: str, seed: int, trials: int, max_trials: int, width: float) -> str:
    """A context unit's file name: `<label>-seed<k>-trials<n>` for a fixed budget, else with the cap and width."""
    budget = f"trials{trials}" if max_trials == trials else f"trials{trials}to{max_trials}-width{width}"
    return f"{label}-seed{seed}-{budget}"


def context_study(out: Path, sources: Sequence[Path] = DEFAULT_SOURCES,
                  frictions: Sequence[float] = CONTEXT_FRICTIONS, seeds: Sequence[int] = tuple(range(10)),
                  budget: ContextBudget = DEFAULT_BUDGET, workers: int = 1, backend: str = "local",
                  address: str | None = None) -> str:  # fmt: skip
    """Similarity weights on rock at `frictions` and on every preset, per context seed (the units not yet in
    out/context run); returns the summary table."""
    folder = out / "context"
    targets = [("rock", f) for f in frictions] + [("rock", None), ("concrete", None), ("grass", None)]
    tasks = []
    for terrain, friction in targets:
        label = f"{terrain}-{'preset' if friction is None else friction}"
        for seed in seeds:
            path = folder / f"{context_file_stem(label, seed, *budget)}.json"
            tasks.append(([str(s) for s in sources], terrain, friction, seed, budget, str(path)))
    todo = [t for t in tasks if not Path(t[5]).is_file()]
    run_units(context_unit, todo, workers, "context", backend, address)
    from offroad_sim.adaptation.context_study import context_summary

    return context_summary([json.loads(Path(t[5]).read_text()) for t in tasks])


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


def run_protocol(out: Path, sources: Sequence[Path] = DEFAULT_SOURCES, targets: list[str] | None = None,
                 seeds: list[int] | None = None, workers: int = 1, backend: str = "local",
                 address: str | None = None) -> None:  # fmt: skip
    """The adaptation protocol on `targets` (default: every one of protocol.TARGETS) with each target's
    pipeline seeds (or `seeds`); the units not yet in out/<target>/parts run."""
    from offroad_sim.adaptation.protocol import TARGETS, target_config, target_folder

    targets = list(TARGETS) if targets is None else targets
    for name in targets:  # before any work
        check_protocol(target_folder(out, TARGETS[name]), target_config(TARGETS[name]))
    per_target = []
    for name in targets:
        target = TARGETS[name]
        folder = target_folder(out, target)
        config = folder / "config.json"
        if not config.is_file():
            write_json(config, {**provenance(sources), "target": dataclasses.asdict(target),
                                "config": dataclasses.asdict(target_config(target))})  # fmt: skip
        target_seeds = seeds if seeds is not None else target.seeds
        per_target.append([([str(s) for s in sources], name, seed, str(out)) for seed in target_seeds])
    # Seed k of every target before seed k + 1 of any: a sweep that stops early has seeds on every target.
    tasks = [t for rank in itertools.zip_longest(*per_target) for t in rank if t is not None]
    # Every seed of every target without the long LfS baseline first, then the long baselines: a sweep that
    # stops early has the whole table but one column.
    for long_baseline in (False, True):
        what = "adaptation (long LfS)" if long_baseline else "adaptation"
        run_units(pipeline_unit, [(*t, long_baseline) for t in tasks], workers, what, backend, address)


def target_section(out: Path, name: str, sources: list, folders: list[Path], seeds: list[int] | None
                   ) -> tuple[list[str], dict[str, Any] | None]:  # fmt: skip
    """(the report's Markdown lines, its numbers or None without a finished seed) of target `name`."""
    from offroad_sim.adaptation.claims import markdown, target_report
    from offroad_sim.adaptation.methods import friction_linear_for
    from offroad_sim.adaptation.protocol import TARGETS, target_config, target_folder

    target = TARGETS[name]
    folder, cfg = target_folder(out, target), target_config(target)
    check_protocol(folder, cfg)
    weights = friction_linear_for(cfg, folders)
    wanted = seeds or target.seeds
    text = [f"## {name}: {target.description}", ""]
    runs, missing = read_runs(cfg, sources, wanted, folder, weights)
    short = dataclasses.replace(cfg, lfs_multiplier=0)
    if missing and len(shorter := read_runs(short, sources, wanted, folder, weights)[0]) > len(runs):
        runs, missing = shorter, [s for s in wanted if s not in {r.seed for r in shorter}]
        text += [f"LfS x{cfg.lfs_multiplier} is not finished on every seed: the table leaves it out.", ""]
    if not runs:
        again = f"--targets {name}" + (" --seeds " + " ".join(map(str, seeds)) if seeds else "")
        return [*text, f"No finished seed yet (run: python -m offroad_sim.benchmark run {again}).", ""], None
    numbers = {**target_report(runs), "unfinished_seeds": missing}
    text += [markdown(numbers, [s.name for s in sources]), ""]
    if missing:
        text += [f"Unfinished seeds (not in the table): {missing}.", ""]
    return text, numbers


def report(out: Path, sources: Sequence[Path] = DEFAULT_SOURCES, targets: list[str] | None = None,
           seeds: list[int] | None = None) -> tuple[str, dict[str, Any]]:
    """(the Markdown report, its numbers as JSON-ready data) of the finished seeds of `targets` (default all)
    in benchmark folder `out`: seed-level bootstrap CIs and the claims C3, C4."""
    from offroad_sim.adaptation.protocol import TARGETS
    from offroad_sim.sources.loading import load_sources

    loaded = load_sources(list(sources))
    reports, text = {}, ["# Off-road benchmark: CARoL on the held-out rock targets", ""]
    for name in TARGETS:
        if targets is None or name in targets:
            lines, numbers = target_section(out, name, loaded, list(sources), seeds)
            text += lines
            if numbers is not None:
                reports[name] = numbers
    return "\n".join(text), {**provenance(sources), "targets": reports}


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


