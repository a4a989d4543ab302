"""CARoL quality's eta, chosen on training targets only (`python -m offroad_sim.online eta`).

The training targets are the rock field's training pool (terrain preset rock-train: training geometry seeds,
disjoint from the held-out rock field and ridge routes) at fixed frictions across the crossover. Per training
target and seed, the evidence is: the context weights' errors (the benchmark's context budget), the quality
trials' advantages (the benchmark's number per source) and each source's success on `episodes` independent
episodes (reset seeds ETA_EVAL); carol.quality.choose_eta picks the eta of the best mean expected success.
Each (target, seed) is one file <out>/eta/<target>/seed<s>.json; the choice is <out>/eta.json.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from offroad_sim.online.protocol import ETA_EVAL, OnlineConfig
from runkit.runs import write_json

TRAINING_TERRAIN = "rock-train"
"""The preset of the training targets (the rock field's generator on training geometry seeds)."""
TRAINING_TARGETS = {f"rock-train-{mu:.2f}": mu for mu in (0.50, 0.60, 0.70)}
"""Training target name -> its fixed friction."""


def evidence_part(cfg: OnlineConfig, target: str, seed: int, episodes: int) -> dict[str, Any]:
    """errors, advantages and success of the sources on training target `target` at pipeline `seed`."""
    from carol.quality import source_advantages
    from offroad_sim.adaptation.context import explorer_policy, measure_context
    from offroad_sim.adaptation.pipeline import source_successes
    from offroad_sim.env import OffroadNavEnv
    from offroad_sim.online.runner import benchmark_sources
    from offroad_sim.seeds import QUALITY_TRIALS

    sources, mu = benchmark_sources(), TRAINING_TARGETS[target]
    acfg = dataclasses.replace(cfg.adapt_config(TRAINING_TERRAIN), friction=mu)
    context = measure_context(sources, TRAINING_TERRAIN, mu, explorer_policy(acfg, sources, seed), cfg.context_trials,
                              seed, temperature=cfg.temperature, progress=False)  # fmt: skip
    env = OffroadNavEnv(terrain=TRAINING_TERRAIN, friction=mu)
    quality = source_successes(sources, env, QUALITY_TRIALS, seed, cfg.quality_episodes)
    return {
        "errors": context.errors.tolist(),
        "advantages": source_advantages(quality).tolist(),
        "success": [float(np.mean(s)) for s in source_successes(sources, env, ETA_EVAL, seed, episodes)],
    }


def choose(out: Path, cfg: OnlineConfig, seeds: list[int], episodes: int) -> dict[str, Any]:
    """Compute the missing evidence files under <out>/eta, choose eta on all of it and write <out>/eta.json."""
    from carol.quality import QualityEvidence, choose_eta

    evidence = {}
    for target in TRAINING_TARGETS:
        for seed in seeds:
            path = out / "eta" / target / f"seed{seed}.json"
            if not path.is_file():
                write_json(path, evidence_part(cfg, target, seed, episodes))
            part = json.loads(path.read_text())
            evidence[f"{target} seed{seed}"] = QualityEvidence(*(np.asarray(part[k]) for k in
                                                                 ("errors", "advantages", "success")))  # fmt: skip
    choice = choose_eta(evidence, cfg.temperature)
    result = {"eta": choice.eta, "expected_success": {str(k): v for k, v in choice.scores.items()},
              "training_targets": TRAINING_TARGETS, "seeds": seeds, "episodes": episodes}  # fmt: skip
    write_json(out / "eta.json", result)
    return result
