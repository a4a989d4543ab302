"""One unit of the changing-ground benchmark, and a resumable plan of them.

    from offroad_sim.online.runner import run_plan
    run_plan(Path("benchmarks/results/online"), OnlineConfig(), [("ridge-patches", "CARoL online", 0)])

Adapted methods and SK go through offroad_sim.adaptation.pipeline's unit functions (context_part,
method_part, policy_part), so CARoL here is the held-out pipeline's CARoL on these targets; the other
evaluation-only methods drive the same evaluation reset seeds (paired episodes).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from offroad_sim.online.protocol import (
    ADAPTED,
    TARGETS,
    OnlineConfig,
    Unit,
    check_config,
    eval_seeds,
    unit_path,
)
from runkit.errors import UsageError

ETA_FILE = "eta.json"
"""The file in the benchmark folder with eta as chosen on the training targets (offroad_sim.online.eta)."""


@cache
def benchmark_sources() -> list:
    """The concrete and grass sources of the held-out benchmark (source seed 0), loaded once per process."""
    from offroad_sim.adaptation.protocol import SOURCE_SEEDS
    from offroad_sim.sources.loading import load_sources

    return load_sources(list(SOURCE_SEEDS[0]))


def resolved_eta(out: Path, cfg: OnlineConfig) -> float:
    """cfg.eta, or the eta of <out>/eta.json; UsageError without either."""
    if cfg.eta is not None:
        return cfg.eta
    path = out / ETA_FILE
    if not path.is_file():
        raise UsageError(f"CARoL quality needs eta: pass --eta or choose it first (python -m offroad_sim.online eta "
                         f"--out {out})")  # fmt: skip
    return float(json.loads(path.read_text())["eta"])


def traced_part(env, act, reset_seeds: list[int], keep: int, online: bool) -> dict[str, Any]:
    """The episodes of `act` on `env` (an offroad_sim.online.policies.Trace) from `reset_seeds`; with `online`,
    every change's latency, the censored count and the first `keep` episodes' traces."""
    from offroad_sim.episodes import run_episode
    from offroad_sim.online.latency import crossing_latencies

    results, traces = [], []
    latencies: list[int] = []
    censored = 0
    for i, reset_seed in enumerate(reset_seeds):
        results.append(run_episode(env, act, reset_seed).to_dict())
        if online:
            found, missed = crossing_latencies(env.friction, env.weight)
            latencies, censored = latencies + found, censored + missed
            if i < keep:
                traces.append({"seed": reset_seed, "friction": env.friction, "weight": env.weight})
    part: dict[str, Any] = {"results": results}
    if online:
        part.update(latencies=latencies, censored=censored, traces=traces)
    return part


def method_weights(out: Path, cfg: OnlineConfig, unit: Unit, parts) -> np.ndarray:
    """The source weights of an adapted method or of CARoL whole (computing the context unit when needed)."""
    from carol import uniform_weights
    from offroad_sim.adaptation.pipeline import carol_weights, context_part

    target, method, seed = unit
    if method == "PD":
        return uniform_weights(2)
    acfg, sources = cfg.adapt_config(target), benchmark_sources()
    context = context_part(acfg, sources, seed, parts, progress=False)[0]
    if method == "CARoL quality":
        acfg = dataclasses.replace(acfg, quality_eta=resolved_eta(out, cfg))
    return carol_weights(acfg, sources, context, seed, parts)[0]


def evaluated_part(cfg: OnlineConfig, unit: Unit, weights: np.ndarray | None) -> dict[str, Any]:
    """The part of an evaluation-only method (CARoL online, CARoL whole, oracle switcher)."""
    from offroad_sim.online import policies

    target, method, seed = unit
    sources = benchmark_sources()
    if method == "CARoL online":
        from offroad_sim.env import OffroadNavEnv

        env, act = policies.online_method(sources, OffroadNavEnv(terrain=target), cfg.temperature, cfg.half_life)
    elif method == "CARoL whole":
        assert weights is not None
        env, act = policies.whole_method(sources, weights, target, seed)
    else:
        env, act = policies.oracle_method(sources, target)
    part = traced_part(env, act, eval_seeds(seed, cfg.eval_episodes), cfg.trace_episodes, method == "CARoL online")
    return part if weights is None else {**part, "weights": weights.tolist()}


def run_unit(task: tuple[str, OnlineConfig, Unit]) -> str:
    """Compute one unit (skipped when its file exists); returns its file."""
    import torch

    from offroad_sim.adaptation.methods import Method
    from offroad_sim.adaptation.pipeline import PartStore, method_part, policy_part, timed

    torch.set_num_threads(1)
    out, cfg, unit = Path(task[0]), task[1], task[2]
    target, method, seed = unit
    parts = PartStore(out / target / "parts")
    if method.startswith("SK "):
        source = benchmark_sources()[["SK concrete", "SK grass"].index(method)]
        policy_part(cfg.adapt_config(target), method, source.model, seed, parts, progress=False)
    elif method in ADAPTED:
        weights = method_weights(out, cfg, unit, parts)
        method_part(cfg.adapt_config(target), benchmark_sources(), Method(method, weights, 0.0), seed, parts,
                    out / target / "models", progress=False)  # fmt: skip
    else:
        blend = method_weights(out, cfg, unit, parts) if method == "CARoL whole" else None
        parts.get_or_make(seed, method, timed(lambda: evaluated_part(cfg, unit, blend)))
    return str(unit_path(out, unit))


def run_plan(out: Path, cfg: OnlineConfig, units: list[Unit], workers: int = 1,
             on_done: Callable[[Unit], None] | None = None) -> int:  # fmt: skip
    """Compute the `units` whose files do not exist yet under `out`, in order; returns how many ran. UsageError
    for an unknown target or a folder made with other settings."""
    from runkit.sweep import run_tasks

    unknown = sorted({u[0] for u in units} - set(TARGETS))
    if unknown:
        raise UsageError(f"unknown targets {', '.join(unknown)}; choose from: {', '.join(TARGETS)}")
    todo = [u for u in units if not unit_path(out, u).is_file()]
    check_config(out, cfg)
    if any(u[1] == "CARoL quality" for u in todo):
        resolved_eta(out, cfg)
    tasks = [(str(out), cfg, u) for u in todo]
    run_tasks(run_unit, tasks, workers, on_done=lambda i, _: on_done(todo[i]) if on_done else None)
    return len(todo)
