"""Online context on LunarLander: gravity or wind changed mid-episode, the TD3 sources T1..T4 mixed under
streaming weights (carol.OnlineWeights + carol.MixturePolicy) against the same mixture under weights fixed
from the episode's first steps.

A scenario starts an episode on one source task and switches to another at `switch_step` (the Box2D world's
gravity and the constant wind are set then; the next reset restores the first task). Both methods feed the
weights only free-flight transitions (experiments.lunarlander.transitions: contacts are unpredictable);
"fixed" stops updating after the first `switch_step` steps (no forgetting: the batch weights of those
transitions), "online" keeps updating with forgetting. Errors are scaled by the change's variance on the sources'
own data (carol.online.source_change_variance), mean-reduced: carol's normalised space, where its default
temperature 0.1 applies. Latency: steps after the switch until the new task's
source outweighs the old one's (censored when it never does). Episodes are paired by reset seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

import carol
from carol.online import source_change_variance
from experiments.lunarlander.env import ConstantWindLunarLander, make_lunar_lander
from experiments.lunarlander.tasks import SOURCE_TASKS, Task

SCENARIOS: dict[str, tuple[str, str]] = {"gravity": ("T1", "T2"), "wind": ("T2", "T4")}
"""Scenario -> (the source task an episode starts on, the one it switches to): gravity -5 -> -10 m/s^2 with no
wind; wind 0 -> 10 at gravity -10."""
RESET_SEED = 2_000_000
"""Episode i of a run plays reset seed RESET_SEED + i (apart from the context seeds of experiments.lunarlander)."""


class SwitchingTask(gym.Wrapper):
    """Switches a ConstantWindLunarLander to task `after` (gravity, wind) once `at_step` steps are done."""

    def __init__(self, env: gym.Env, after: Task, at_step: int) -> None:
        super().__init__(env)
        lander = env.unwrapped
        if not isinstance(lander, ConstantWindLunarLander):
            raise TypeError(f"SwitchingTask needs a ConstantWindLunarLander, got {type(lander).__name__}")
        self.lander = lander
        self.before: Task = (lander.gravity, lander.constant_wind)
        self.after, self.at_step = after, at_step
        self.steps = 0

    def reset(self, **kwargs):
        self.lander.constant_wind = self.before[1]  # the world, and its gravity, are rebuilt by the reset
        self.steps = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        if self.steps == self.at_step:
            self.lander.world.gravity = (0.0, self.after[0])
            self.lander.constant_wind = self.after[1]
        self.steps += 1
        return self.env.step(action)


@dataclass(frozen=True)
class Episode:
    """One episode of one method: its return, whether it reached the switch, the latency (None: censored or no
    switch) and the new task's source's weight after every step."""

    seed: int
    episode_return: float
    switched: bool
    latency: int | None
    new_weight: list[float]


def play(env: SwitchingTask, sources: list[carol.Source], online: carol.OnlineWeights, seed: int,
         frozen: bool, new: int, old: int) -> Episode:  # fmt: skip
    """One episode of the mixture under `online`, fed the free-flight transitions (only the first
    `env.at_step` steps' when `frozen`); `new`/`old`: the indices of the switched-to and the first task's
    sources."""
    policy = carol.MixturePolicy(sources, online)
    online.reset()
    obs, _ = env.reset(seed=seed)
    total, trace, done, latency = 0.0, [], False, None
    while not done:
        action = policy(obs)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
        if env.lander.last_step_in_free_flight and not terminated and not (frozen and env.steps > env.at_step):
            online.update(obs, action, next_obs)
        total, obs = total + float(reward), next_obs
        weights = online.weights
        trace.append(float(weights[new]))
        if latency is None and env.steps > env.at_step and weights[new] > weights[old]:
            latency = env.steps - env.at_step
    return Episode(seed, total, env.steps > env.at_step, latency, trace)


def run_scenario(sources: list[carol.Source], scenario: str, episodes: int, switch_step: int,
                 temperature: float, half_life: float) -> dict[str, list[Episode]]:  # fmt: skip
    """Method ("online", "fixed") -> its episodes of `scenario`, reset seeds RESET_SEED + 0..episodes-1."""
    first, then = SCENARIOS[scenario]
    names = list(SOURCE_TASKS)
    old, new = names.index(first), names.index(then)
    env = SwitchingTask(make_lunar_lander(*SOURCE_TASKS[first], continuous=True), SOURCE_TASKS[then], switch_step)
    models = [s.transition_model for s in sources if s.transition_model is not None]
    if len(models) != len(sources):
        raise ValueError("every source needs its transition model (transition.pt)")
    scale = source_change_variance(models)
    weights = {"online": carol.OnlineWeights(models, temperature, half_life=half_life, scale=scale),
               "fixed": carol.OnlineWeights(models, temperature, scale=scale)}  # fmt: skip
    return {name: [play(env, sources, w, RESET_SEED + i, name == "fixed", new, old) for i in range(episodes)]
            for name, w in weights.items()}  # fmt: skip


def as_json(found: carol.Interval | None) -> dict[str, float] | None:
    """A carol.t_interval result as JSON: mean, low, high and n (None stays None)."""
    return None if found is None else {"mean": found.mean, "low": found.low, "high": found.high, "n": found.n}


def summary(results: dict[str, list[Episode]]) -> dict[str, Any]:
    """Per method: return (t interval over episodes), median latency and how many switches were tracked; the
    paired return difference online - fixed with its verdict."""
    out: dict[str, Any] = {}
    for name, episodes in results.items():
        lat = [e.latency for e in episodes if e.latency is not None]
        out[name] = {"return": as_json(carol.t_interval(np.array([e.episode_return for e in episodes]))),
                     "latency_steps_median": float(np.median(lat)) if lat else None,
                     "switches": sum(e.switched for e in episodes), "tracked": len(lat)}  # fmt: skip
    diff = np.array([a.episode_return - b.episode_return for a, b in zip(results["online"], results["fixed"],
                                                                         strict=True)])  # fmt: skip
    found = carol.t_interval(diff)
    out["online - fixed return"] = {"interval": as_json(found), "verdict": carol.verdict(found, min_seeds=2)}
    return out


def online_report(sources: list[carol.Source], scenarios: list[str], episodes: int, switch_step: int,
                  temperature: float, half_life: float) -> dict[str, Any]:  # fmt: skip
    """The settings and, per scenario, `summary` of `run_scenario`."""
    return {"switch_step": switch_step, "temperature": temperature, "half_life": half_life, "episodes": episodes,
            "scenarios": {s: {"tasks": list(SCENARIOS[s]),
                              **summary(run_scenario(sources, s, episodes, switch_step, temperature, half_life))}
                          for s in scenarios}}  # fmt: skip
