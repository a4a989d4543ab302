"""Step 1-2 of the adaptation: drive the target, score each source's transition model, weigh the sources.

`measure_context` is the one weights pipeline: the adaptation uses it with its configured explorer, and
`python -m offroad_sim.context weights` sweeps it over target terrains and frictions.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm import tqdm

from carol import (
    Source,
    Transitions,
    deterministic_action,
    prediction_errors,
    read_weights_report,
    similarity_weights,
    weight_interval,
)
from carol.similarity import Reduction, Space
from offroad_sim import seeds
from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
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
    trials: int
    """Number of context episodes they came from."""
    interval: np.ndarray
    """Bootstrap 90% interval of each weight over the episodes (carol.weight_interval), shape (n_sources, 2)."""

    @property
    def width(self) -> float:
        """The widest weight interval (0: the data have pinned every weight; 1: nothing is known)."""
        return float(np.ptp(self.interval, axis=1).max())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: errors, weights, transitions, trials, interval, width."""
        return {"errors": self.errors.tolist(), "weights": self.weights.tolist(), "transitions": self.transitions,
                "trials": self.trials, "interval": self.interval.tolist(), "width": self.width}  # fmt: skip

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ContextWeights:
        """The inverse of `to_dict` (extra keys, such as a part's time_s, are ignored)."""
        return cls(np.asarray(data["errors"]), np.asarray(data["weights"]), data["transitions"], data["trials"],
                   np.asarray(data["interval"]))  # fmt: skip


def given_context(path: str | os.PathLike[str], sources: list[Source]) -> ContextWeights:
    """The ContextWeights of a `python -m carol weights --json` file, in the order of `sources` (its errors,
    weights, interval, transitions and episodes); ValueError naming the file when it does not fit them."""
    report = read_weights_report(path, [s.name for s in sources])
    return ContextWeights(np.asarray(report.errors), np.asarray(report.weights), report.data.transitions,
                          report.data.episodes, np.asarray(report.interval))  # fmt: skip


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
    return noisy(deterministic_action(sources[0].model), cfg.explorer_noise, seed)


def measure_context(
    sources: list[Source],
    terrain: str,
    friction: float | None,
    act: Policy,
    trials: int,
    seed: int,
    *,
    max_trials: int | None = None,
    width: float = 1.0,
    reduction: Reduction = "huber",
    space: Space = "normalized",
    temperature: float = 0.1,
    desc: str = "context trials",
    progress: bool = True,
) -> ContextWeights:
    """Episodes of `act` on the target (reset seeds seeds.context_seeds of run `seed`), each source's prediction
    error on them (carol.prediction_errors) and the similarity weights (carol.similarity_weights).

    A sequential budget: first `trials` episodes; then, while the bootstrap 90% interval of some weight over the
    episodes (carol.weight_interval) is wider than `width` and fewer than `max_trials` (default: `trials`, a
    fixed budget) were driven, as many again (doubling, at most up to `max_trials`). The episodes are the same
    prefix of one stream whatever the budget, so a seed that stops at `trials` has exactly the fixed-budget
    result. The bootstrap needs several episodes: from a single one it gives width 0."""
    cap = trials if max_trials is None else max_trials
    if cap < trials:
        raise ValueError(f"max_trials ({cap}) must be at least trials ({trials})")
    stream = ContextStream(sources, terrain, friction, act, seed, cap)
    with tqdm(total=trials, desc=desc, leave=False, disable=not progress) as bar:
        return sequential_weights(stream, trials, cap, width, reduction, space, temperature, bar)


class ContextStream:
    """The context episodes of one run seed on a target, driven on demand and kept: `prefix(n)` gives the first
    n, so several budgets read one stream (the same episodes a fresh measure_context would drive)."""

    def __init__(self, sources: list[Source], terrain: str, friction: float | None, act: Policy, seed: int,
                 cap: int) -> None:  # fmt: skip
        self.models = [model for s in sources if (model := s.transition_model) is not None]
        if len(self.models) != len(sources):
            raise ValueError("every source needs a transition model for the context weights")
        self.seed = seed
        self._env = OffroadNavEnv(terrain=terrain, friction=friction)
        self._act = act
        self._reset_seeds = seeds.context_seeds(seed, cap)
        self._episodes: list[Transitions] = []

    def prefix(self, trials: int, bar=None) -> tuple[list[Transitions], list[int]]:
        """(the non-empty episodes among the first `trials`, their lengths), driving the ones not driven yet."""
        for reset_seed in self._reset_seeds[len(self._episodes) : trials]:
            self._episodes.append(collect_episodes(self._env, self._act, [reset_seed], progress=False)[0])
            if bar is not None:
                bar.update(1)
        parts = [e for e in self._episodes[:trials] if len(e)]  # none when the physics diverged on the first step
        return parts, [len(e) for e in parts]


def sequential_weights(stream: ContextStream, trials: int, cap: int, width: float, reduction: Reduction, space: Space,
                       temperature: float, bar=None) -> ContextWeights:  # fmt: skip
    """The weights of measure_context's sequential budget (first `trials`, doubling up to `cap` while a weight's
    interval is wider than `width`) on the episodes of `stream`."""
    while True:
        parts, lengths = stream.prefix(trials, bar)
        data = Transitions.concatenate(parts)
        errors = prediction_errors(stream.models, data, reduction=reduction, space=space)
        interval = weight_interval(stream.models, data, lengths, reduction=reduction, space=space,
                                   temperature=temperature, seed=stream.seed)  # fmt: skip
        found = ContextWeights(errors, similarity_weights(errors, temperature), len(data), trials, interval)
        if found.width <= width or trials >= cap:
            return found
        trials = min(2 * trials, cap)
        if bar is not None:
            bar.total = trials
            bar.refresh()
