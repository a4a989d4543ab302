"""The held-out benchmark's units and its flat summary (`python -m offroad_sim.benchmark run` / `summary`).

    from offroad_sim.adaptation.heldout import run_plan, summary_rows
    run_plan(Path("benchmarks/results/offroad"), units=[("rock-0.60", 0, 0, "CARoL")])
    rows = summary_rows(Path("benchmarks/results/offroad"))

A unit (offroad_sim.adaptation.protocol.Unit) is computed by the adaptation pipeline's own unit functions
(offroad_sim.adaptation.pipeline: context_part, policy_part, method_part), so a benchmark unit and the same
unit of an `adapt` run are one computation.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.adaptation.methods import Method
from offroad_sim.adaptation.protocol import (
    CEILING,
    CONTEXT_METHODS,
    PROTOCOL,
    QUALITY,
    QUALITY_ETA,
    SOURCE_SEEDS,
    TARGETS,
    Unit,
    target_config,
    unit_folder,
)
from runkit.errors import UsageError
from runkit.runs import write_json

ROLES = ("concrete", "grass")
"""The sources' roles, in the order of every source pair (`weight_concrete` is the first source's weight)."""
INPUT_PARTS = ("context", "quality")
"""Parts of a seed folder that feed the methods (context weights, quality trials) and are no method's row."""
SOURCES_RECORD = "heldout_sources.json"
"""The file in the benchmark folder with the sha256 of every source file the held-out units were made with."""
ROW_KEYS = ("target", "friction", "method", "weight_concrete", "pipeline_seed", "source_seed", "episodes",
            "successes", "roll_mean_deg", "pitch_mean_deg")  # fmt: skip
"""The keys of a summary row, in order."""


def unit_path(out: Path, unit: Unit) -> Path:
    """The file of `unit` under benchmark folder `out` (the PartStore layout)."""
    from offroad_sim.adaptation.pipeline import file_stem

    target, source_seed, seed, method = unit
    return unit_folder(out, target, source_seed) / "parts" / f"seed{seed}" / f"{file_stem(method)}.json"


def file_digests(source_seeds: Sequence[int], ceiling: bool) -> dict[str, str]:
    """sha256 of every file of the source pairs of `source_seeds` (and the ceiling's model), by repository-relative
    path."""
    files = [f for k in source_seeds for pair in SOURCE_SEEDS[k] for f in pair]
    files += [CEILING / "model.zip"] if ceiling else []
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        raise UsageError(f"missing source files: {', '.join(missing)} (train and export them: see their model cards)")
    from runkit.provenance import repo_relative

    return {repo_relative(f): hashlib.sha256(f.read_bytes()).hexdigest() for f in files}


def check_record(out: Path, digests: dict[str, str]) -> None:
    """Refuse (UsageError) a benchmark folder whose units were made with other source files; add `digests` to its
    record otherwise."""
    path = out / SOURCES_RECORD
    recorded = json.loads(path.read_text()) if path.is_file() else {}
    differ = sorted(f for f, d in digests.items() if recorded.get(f, d) != d)
    if differ:
        raise UsageError(f"{out} holds units made with other versions of {', '.join(differ)} (see {path}); "
                         "pass another --out")  # fmt: skip
    write_json(path, {**recorded, **digests})


def check_config(out: Path, target: str) -> None:
    """Write `out`/<target>/config.json (the target's settings: target_config, with provenance) for a new
    target; refuse (UsageError) one whose recorded settings differ from today's, whose units would be stale."""
    import sys

    from runkit.provenance import git_commit, versions

    wanted = json.loads(json.dumps(dataclasses.asdict(target_config(TARGETS[target]))))
    path = out / target / "config.json"
    if path.is_file():
        recorded = json.loads(path.read_text()).get("config", {})
        changed = [f"{k} {recorded.get(k)!r} (now {v!r})" for k, v in wanted.items() if recorded.get(k) != v]
        if changed:
            raise UsageError(f"{path.parent} was made with other settings: {', '.join(changed)}; use another --out")
        return
    write_json(path, {"command": "python -m offroad_sim.benchmark " + " ".join(sys.argv[1:]),
                      "target": dataclasses.asdict(TARGETS[target]), "config": wanted, "versions": versions(),
                      "git_commit": git_commit()})  # fmt: skip


@cache
def _sources(source_seed: int) -> list:
    """The source pair of `source_seed`, loaded once per process."""
    from offroad_sim.sources.loading import load_sources

    return load_sources(list(SOURCE_SEEDS[source_seed]))


@cache
def _ceiling():
    from stable_baselines3 import PPO

    return PPO.load(CEILING / "model.zip", device="cpu")


def run_unit(task: tuple[str, Unit]) -> str:
    """Compute one unit (skipped when its file exists; the context methods compute the context unit first)."""
    out, unit = Path(task[0]), task[1]
    import torch

    from offroad_sim.adaptation.pipeline import PartStore, method_part, policy_part

    torch.set_num_threads(1)
    target, source_seed, seed, method = unit
    cfg, folder = target_config(TARGETS[target]), unit_folder(out, target, source_seed)
    parts = PartStore(folder / "parts")
    if method == "ceiling":
        policy_part(cfg, method, _ceiling(), seed, parts, progress=False)
        return str(unit_path(out, unit))
    sources = _sources(source_seed)
    if method.startswith("SK "):
        policy_part(cfg, method, sources[ROLES.index(method[3:])].model, seed, parts, progress=False)
        return str(unit_path(out, unit))
    if method == QUALITY:
        cfg, chosen = quality_method(cfg, sources, seed, parts)
    else:
        chosen = listed_method(cfg, sources, seed, parts, method)
    method_part(cfg, sources, chosen, seed, parts, folder / "models", progress=False)
    return str(unit_path(out, unit))


def listed_method(cfg: AdaptConfig, sources: list, seed: int, parts, name: str) -> Method:
    """Method `name` of the adaptation methods (offroad_sim.adaptation.methods), with the seed's context weights
    where it needs them (computed into `parts` when missing)."""
    from offroad_sim.adaptation.methods import methods
    from offroad_sim.adaptation.pipeline import context_part

    weights = np.full(len(sources), 1 / len(sources))  # CARoL's weights where the method needs none
    if name in CONTEXT_METHODS:
        weights = context_part(cfg, sources, seed, parts, progress=False)[0].weights
    return {m.name: m for m in methods(cfg, len(sources), weights)}[name]


def quality_method(cfg: AdaptConfig, sources: list, seed: int, parts) -> tuple[AdaptConfig, Method]:
    """(cfg at QUALITY_ETA, CARoL quality with its weights), the seed's context and quality-trial parts computed
    into `parts` when missing."""
    from offroad_sim.adaptation.pipeline import carol_weights, context_part

    cfg = dataclasses.replace(cfg, quality_eta=QUALITY_ETA)
    context = context_part(cfg, sources, seed, parts, progress=False)[0]
    return cfg, Method(QUALITY, carol_weights(cfg, sources, context, seed, parts)[0], 0.0)


def run_plan(out: Path, units: list[Unit], workers: int = 1, on_done: Callable[[Unit], None] | None = None,
             backend: str = "local", address: str | None = None) -> int:  # fmt: skip
    """Compute the `units` whose files do not exist yet under `out`, in order; returns how many ran. `on_done`
    runs in this process as each finishes."""
    from runkit.sweep import run_tasks

    todo = [u for u in units if not unit_path(out, u).is_file()]
    for target in dict.fromkeys(u[0] for u in todo):
        check_config(out, target)
    check_record(out, file_digests(sorted({u[1] for u in todo}), any(u[3] == "ceiling" for u in todo)))
    tasks = [(str(out), u) for u in todo]
    run_tasks(run_unit, tasks, workers, on_done=lambda i, _: on_done(todo[i]) if on_done else None,
              backend=backend, address=address)  # fmt: skip
    return len(todo)


def unit_row(unit: Unit, part: dict[str, Any], context: dict[str, Any] | None,
             quality: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """One summary row of a unit's part (`context` and `quality`: the context and quality-trial parts of its
    seed, for the chosen weight of CARoL, CARoL+ and CARoL quality)."""
    target, source_seed, seed, method = unit
    results = part["results"]
    weight = {"SK concrete": 1.0, "SK grass": 0.0, "PD": 0.5}.get(method)
    if method.startswith("fixed w="):
        weight = float(method[8:])
    if method == QUALITY:
        weight = None if context is None or quality is None else quality_weight(context, quality)
    elif method in CONTEXT_METHODS and context is not None:
        weight = float(context["weights"][0])
    n = len(results)
    return {"target": target, "friction": TARGETS[target].friction, "method": method, "weight_concrete": weight,
            "pipeline_seed": seed, "source_seed": source_seed, "episodes": n,
            "successes": int(sum(r["success"] for r in results)),
            "roll_mean_deg": sum(r["mean_abs_roll"] for r in results) / n,
            "pitch_mean_deg": sum(r["mean_abs_pitch"] for r in results) / n}  # fmt: skip


def summary_rows(out: Path) -> list[dict[str, Any]]:
    """One row per finished unit under benchmark folder `out` (the context units aside), sorted by target,
    method, source seed and pipeline seed."""
    rows = []
    for target in TARGETS:
        for folder in sorted((out / target).glob("sources*/parts/seed*")):
            source_seed, seed = int(folder.parent.parent.name[7:]), int(folder.name[4:])
            context, quality = (_read_part(folder / f"{name}.json") for name in INPUT_PARTS)
            for path in sorted(folder.glob("*.json")):
                if path.stem in INPUT_PARTS:
                    continue
                part = json.loads(path.read_text())
                rows.append(unit_row((target, source_seed, seed, method_of(path.stem)), part, context, quality))
    order = list(TARGETS)
    return sorted(rows, key=lambda r: (order.index(r["target"]), r["method"], r["source_seed"], r["pipeline_seed"]))


def quality_weight(context: dict[str, Any], quality: dict[str, Any]) -> float:
    """The concrete source's quality-aware weight (carol.quality_weights at QUALITY_ETA) of a seed's context and
    quality-trial parts, as the unit computed it."""
    from carol.quality import quality_weights, source_advantages

    advantages = source_advantages(quality["successes"])
    return float(quality_weights(np.asarray(context["errors"]), advantages, PROTOCOL.temperature, QUALITY_ETA)[0])


def _read_part(path: Path) -> dict[str, Any] | None:
    return json.loads(path.read_text()) if path.is_file() else None


def method_of(stem: str) -> str:
    """The method name of a part file's stem (the inverse of pipeline.file_stem)."""
    return stem.replace("plus", "+").replace("_", " ")


def write_summary(out: Path, path: Path | None = None) -> Path:
    """Write `summary_rows(out)` as {"rows": [...]} to `path` (default out/summary.json); returns the path."""
    path = out / "summary.json" if path is None else path
    write_json(path, {"rows": summary_rows(out)})
    return path


def lfs_curves(out: Path, target: str, method: str = "LfS x10") -> dict[tuple[int, int], list[dict[str, float]]]:
    """(pipeline seed, source seed) -> the adaptation curve of `method`'s finished units on `target`."""
    from offroad_sim.adaptation.pipeline import file_stem

    curves = {}
    for path in sorted((out / target).glob(f"sources*/parts/seed*/{file_stem(method)}.json")):
        key = (int(path.parent.name[4:]), int(path.parent.parent.parent.name[7:]))
        curves[key] = json.loads(path.read_text())["curve"]
    return curves
