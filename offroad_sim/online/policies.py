"""The evaluation-only methods as (env, policy) pairs on one target, and the trace their episodes leave.

CARoL online: carol.MixturePolicy under carol.OnlineWeights, fed by carol.OnlineWeightsWrapper (weights uniform
at each reset). Its error scale is each predicted dim's variance of the change on the sources' own data
(carol.online.source_change_variance): the online weights know nothing of the target before it streams in.
CARoL whole: carol.EpisodeBlend under the weights measured once at the start. Oracle switcher: SK concrete
where the friction under the wheels is at least ORACLE_THRESHOLD, SK grass elsewhere.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from carol import MixturePolicy, OnlineWeights, OnlineWeightsWrapper, Source, deterministic_action
from carol.blends import EpisodeBlend, EpisodeBlendWrapper
from carol.online import INFO_KEY, source_change_variance
from offroad_sim.env import OffroadNavEnv
from offroad_sim.online.protocol import ORACLE_THRESHOLD

Policy = Callable[[np.ndarray], np.ndarray]


class Trace(gym.Wrapper):
    """Keeps the last info, and per step (reset included) the friction under the wheels and the first source's
    online weight (NaN without online weights)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.info: dict[str, Any] = {}
        self.friction: list[float] = []
        self.weight: list[float] = []

    def _keep(self, info: dict[str, Any]) -> None:
        self.info = info
        self.friction.append(float(info["friction_under_wheels"]))
        self.weight.append(float(info[INFO_KEY][0]) if INFO_KEY in info else math.nan)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self.friction, self.weight = [], []
        self._keep(info)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._keep(info)
        return obs, reward, terminated, truncated, info


def online_method(sources: list[Source], env: gym.Env, temperature: float, half_life: float) -> tuple[Trace, Policy]:
    """CARoL online on `env` (an OffroadNavEnv): the weights fed by its transitions, uniform at each reset."""
    models = [s.transition_model for s in sources if s.transition_model is not None]
    if len(models) != len(sources):
        raise ValueError("CARoL online needs every source's transition model")
    online = OnlineWeights(models, temperature, half_life=half_life, scale=source_change_variance(models))
    return Trace(OnlineWeightsWrapper(env, online)), MixturePolicy(sources, online)


def whole_method(sources: list[Source], weights: np.ndarray, target: str, seed: int) -> tuple[Trace, Policy]:
    """CARoL whole on `target`: one source per episode, drawn by `weights` (seeded by pipeline `seed`)."""
    blend = EpisodeBlend(sources, weights, seed=seed)
    return Trace(EpisodeBlendWrapper(OffroadNavEnv(terrain=target), blend)), blend


def oracle_method(sources: list[Source], target: str) -> tuple[Trace, Policy]:
    """The oracle switcher on `target` (sources: concrete, grass)."""
    trace = Trace(OffroadNavEnv(terrain=target))
    concrete, grass = (deterministic_action(s.model) for s in sources)

    def act(obs: np.ndarray) -> np.ndarray:
        return concrete(obs) if trace.info["friction_under_wheels"] >= ORACLE_THRESHOLD else grass(obs)

    return trace, act
