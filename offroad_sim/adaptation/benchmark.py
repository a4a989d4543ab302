"""The off-road benchmark's premise and context studies (`python -m offroad_sim.benchmark premise`, `context`,
`context-bias`); its held-out adaptation units are in offroad_sim.adaptation.heldout.

    from offroad_sim.adaptation.benchmark import context_bias, premise

    print(premise(Path("runs/benchmark"), episodes=20))
    print(context_bias(Path("runs/benchmark"), seeds=[0]))

Every unit of work (one source on one preset, one context seed on one target and budget) writes its own JSON
file under the benchmark folder when it ends, atomically; running a command again skips the finished units, so a
stopped sweep continues where it stopped.
"""

from __future__ import annotations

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
    from carol import deterministic_action
    from offroad_sim import seeds
    from offroad_sim.env import OffroadNavEnv
    from offroad_sim.episodes import run_episode, summarise
    from offroad_sim.sources.loading import load_sources

    source = load_sources([(Path(folder) / "model.zip", None)])[0]
    env = OffroadNavEnv(terrain=terrain)
    act = deterministic_action(source.model)
    started = time.perf_counter()
    results = [run_episode(env, act, seeds.CARD_EVAL + i) for i in range(episodes)]
    write_json(Path(path), {"source": repo_relative(folder), "terrain": terrain, "summary": summarise(results),
                            "episodes": [r.to_dict() for r in results],
                            "time_s": time.perf_counter() - started})  # fmt: skip
    return path


def context_unit(task: tuple[list[Any], str, float | None, int, ContextBudget, str]) -> str:
    """One context seed on one target: the weights (offroad_sim.adaptation.context.measure_context) with the
    budget (first batch, cap, width); each source a folder or a [model.zip, transition model] pair."""
    folders, terrain, friction, seed, (trials, max_trials, width), path = task
    _worker_setup()
    from offroad_sim.adaptation.config import AdaptConfig
    from offroad_sim.adaptation.context import measure_context
    from offroad_sim.sources.context_data import context_explorer
    from offroad_sim.sources.loading import load_sources, source_friction

    cfg = AdaptConfig()
    sources = load_sources([Path(f) if isinstance(f, str) else (Path(f[0]), Path(f[1])) for f in folders])
    frictions = [source_friction(Path(f) if isinstance(f, str) else Path(f[0]).parent) for f in folders]
    model = sources[0].transition_model
    if model is None:  # load_sources loads every transition model
        raise ValueError(f"source {sources[0].name} has no transition model")
    started = time.perf_counter()
    found = measure_context(sources, terrain, friction, context_explorer(seed, cfg.explorer_noise), trials, seed,
                            max_trials=max_trials, width=width, reduction=cfg.reduction, space=cfg.space,
                            temperature=cfg.temperature, progress=False)  # fmt: skip
    write_json(Path(path), {"terrain": terrain, "friction": friction, "seed": seed,
                            "sources": [s.name for s in sources],
                            "source_frictions": frictions, "target_dims": len(model.target_dims),
                            "budget": {"trials": trials, "max_trials": max_trials, "width": width},
                            **found.to_dict(), "time_s": time.perf_counter() - started})  # fmt: skip
    return path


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

    lines = [
        "| source | preset | success [95% CI] | abs roll + abs pitch deg [95% CI] | outcomes |",
        "|---|---|---|---|---|",
    ]
    for _, terrain, _, path in tasks:
        data = json.loads(Path(path).read_text())
        eps = data["episodes"]
        wins = sum(e["success"] for e in eps)
        low, high = wilson_interval(wins, len(eps))
        tilt = bootstrap_mean([e["mean_abs_roll"] + e["mean_abs_pitch"] for e in eps])
        lines.append(
            f"| {Path(data['source']).name} | {terrain} | {wins / len(eps):.3f} [{low:.3f}, {high:.3f}] | "
            f"{tilt.mean:.2f} [{tilt.low:.2f}, {tilt.high:.2f}] | {data['summary']['outcomes']} |"
        )
    return "\n".join(lines)  # fmt: skip


def context_file_stem(label: str, seed: int, trials: int, max_trials: int, width: float) -> str:
    """A context unit's file name: `<label>-seed<k>-trials<n>` for a fixed budget, else with the cap and width."""
    budget = f"trials{trials}" if max_trials == trials else f"trials{trials}to{max_trials}-width{width}"
    return f"{label}-seed{seed}-{budget}"


def context_study(out: Path, sources: Sequence[Path | Sequence[Path]] = DEFAULT_SOURCES,
                  frictions: Sequence[float] = CONTEXT_FRICTIONS, seeds: Sequence[int] = tuple(range(10)),
                  budget: ContextBudget = DEFAULT_BUDGET, workers: int = 1, backend: str = "local",
                  address: str | None = None, name: str = "context") -> str:  # fmt: skip
    """Similarity weights on rock at `frictions` and on every preset, per context seed (the units not yet in
    out/`name` run; each source a folder or a (model.zip, transition model) pair); returns the summary table."""
    folder = out / name
    listed = [str(s) if isinstance(s, Path) else [str(p) for p in s] for s in sources]
    targets = [("rock", f) for f in frictions] + [("rock", None), ("concrete", None), ("grass", None)]
    tasks = []
    for terrain, friction in targets:
        label = f"{terrain}-{'preset' if friction is None else friction}"
        for seed in seeds:
            path = folder / f"{context_file_stem(label, seed, *budget)}.json"
            tasks.append((listed, terrain, friction, seed, budget, str(path)))
    todo = [t for t in tasks if not Path(t[5]).is_file()]
    run_units(context_unit, todo, workers, "context", backend, address)
    from offroad_sim.adaptation.context_study import context_summary

    return context_summary([json.loads(Path(t[5]).read_text()) for t in tasks])


BIAS_TARGETS = ((0.55, "rock-0.55"), (0.60, "rock-0.60"), (None, "rock-field"))
"""The context-bias study's rock targets: where the weights cross over, and the preset's own draw."""
BIAS_RULES: dict[str, ContextBudget] = {"fixed 40": (40, 40, 1.0), "fixed 80": (80, 80, 1.0),
                                        "fixed 160": (160, 160, 1.0), "fixed 320": (320, 320, 1.0),
                                        "sequential 40-320": (40, 320, 0.2)}  # fmt: skip
"""The stopping rules compared: fixed budgets and the sequential one (first batch, cap, width)."""
BIAS_REFERENCE: ContextBudget = (1280, 1280, 1.0)
"""The reference budget: four times the default (its first 1,000 trials are the pipeline's, seeds.context_seeds)."""


def bias_unit(task: tuple[list[list[str]], str, float | None, int, str]) -> str:
    """One context seed on one target: the weights of every BIAS_RULES rule and of BIAS_REFERENCE, all read from
    one stream of context episodes (each rule's episodes are a prefix of the reference's)."""
    pairs, terrain, friction, seed, path = task
    _worker_setup()
    from offroad_sim.adaptation.config import AdaptConfig
    from offroad_sim.adaptation.context import ContextStream, sequential_weights
    from offroad_sim.sources.context_data import context_explorer
    from offroad_sim.sources.loading import load_sources

    cfg = AdaptConfig()
    sources = load_sources([(Path(model), Path(transition)) for model, transition in pairs])
    started = time.perf_counter()
    stream = ContextStream(sources, terrain, friction, context_explorer(seed, cfg.explorer_noise), seed,
                           BIAS_REFERENCE[1])  # fmt: skip
    rules = {**BIAS_RULES, "reference": BIAS_REFERENCE}
    found = {name: sequential_weights(stream, *budget, cfg.reduction, cfg.space, cfg.temperature).to_dict()
             for name, budget in rules.items()}  # fmt: skip
    write_json(Path(path), {"terrain": terrain, "friction": friction, "seed": seed,
                            "sources": [[repo_relative(p) for p in pair] for pair in pairs],
                            "budgets": rules, "weights": found, "time_s": time.perf_counter() - started})  # fmt: skip
    return path


def context_bias(out: Path, sources: Sequence[Sequence[Path]], seeds: Sequence[int] = tuple(range(10)),
                 workers: int = 1, backend: str = "local", address: str | None = None) -> str:  # fmt: skip
    """Each stopping rule's weights against the BIAS_REFERENCE budget on BIAS_TARGETS, per context seed (the units
    not yet in out/context-bias run; `sources`: (model.zip, transition model) pairs); returns the table of the
    first source's mean weight, mean signed and absolute difference to the reference, and trials per rule."""
    folder = out / "context-bias"
    pairs = [[str(p) for p in pair] for pair in sources]
    tasks = {(label, seed): (pairs, "rock", friction, seed, str(folder / f"{label}-seed{seed}.json"))
             for friction, label in BIAS_TARGETS for seed in seeds}  # fmt: skip
    todo = [t for t in tasks.values() if not Path(t[4]).is_file()]
    run_units(bias_unit, todo, workers, "context bias", backend, address)
    units = {key: json.loads(Path(t[4]).read_text())["weights"] for key, t in tasks.items()}
    lines = [
        "| target | rule | w(first source) | bias vs reference | abs difference | mean trials |",
        "|---|---|---|---|---|---|",
    ]
    for _, label in BIAS_TARGETS:
        ref = [units[(label, s)]["reference"]["weights"][0] for s in seeds]
        for rule in [*BIAS_RULES, "reference"]:
            w = [units[(label, s)][rule]["weights"][0] for s in seeds]
            d = [a - b for a, b in zip(w, ref, strict=True)]
            trials = [units[(label, s)][rule]["trials"] for s in seeds]
            lines.append(f"| {label} | {rule} | {sum(w) / len(w):.3f} | {sum(d) / len(d):+.3f} | "
                         f"{sum(map(abs, d)) / len(d):.3f} | {sum(trials) / len(trials):.0f} |")  # fmt: skip
    return "\n".join(lines)
