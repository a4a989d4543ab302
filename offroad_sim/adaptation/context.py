"""Step 1-2 of the adaptation: drive the target, score each source's transition model, weigh the sources.

`measure_context` is the one weights pipeline: the adaptation uses it with its configured explorer, and
`python -m offroad_sim.context weights` sweeps it over target terrains and frictions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from carol import Source, prediction_errors, similarity_weights
from offroad_sim import seeds
from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import deterministic_policy
from offroad_sim.sources.context_data import collect_episodes, context_explorer, noisy

Policy = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class ContextWeights:
    """What the context trials on one target gave."""

    errors: np.ndarray
    """Eq. 3 per source (normalised or raw squared error of its transition model), shape (n_sources,)."""
    weights: np.ndarray
    """Eq. 4 softmax weights per source, summing to 1."""
    transitions: int
    """Number of (s, a, s') samples the errors were measured on."""


def explorer_policy(cfg: AdaptConfig, sources: list[Source], seed: int) -> Policy:
    """The context-trial policy named by `cfg.explorer` (the context explorer, scripted driver, uniform random,
    first source), with its noise seeded by `seed`."""
    if cfg.explorer == "manoeuvres":
        return context_explorer(seed, cfg.explorer_noise)
    if cfg.explorer == "scripted":
        return ScriptedDriver(noise_std=cfg.explorer_noise, seed=seed).act
    if cfg.explorer == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: rng.uniform(-1.0, 1.0, 2)
    return noisy(deterministic_policy(sources[0].model), cfg.explorer_noise, seed)


def measure_context(
    sources: list[Source],
    terrain: str,
    friction: float | None,
    act: Policy,
    trials: int,
    seed: int,
    *,
    reduction: str = "huber",
    space: str = "normalized",
    temperature: float = 0.1,
    desc: str = "context trials",
    progress: bool = True,
) -> ContextWeights:
    """`trials` episodes of `act` on the target (reset seeds seeds.TARGET_CONTEXT of run `seed`), each source's
    prediction error on them (carol.prediction_errors) and the similarity weights (carol.similarity_weights)."""
    env = OffroadNavEnv(terrain=terrain, friction=friction)
    data, _ = collect_episodes(env, act, seeds.phase_seeds(seeds.TARGET_CONTEXT, seed, trials), desc, progress)
    errors = prediction_errors([s.transition_model for s in sources], data, reduction=reduction, space=space)
    return ContextWeights(errors, similarity_weights(errors, temperature), len(data))
