"""Transition data for CARoL's context models, collected on OffroadNav (the off-road side of step 1).

The fitting itself is generic and lives in carol/ (`carol.fit_transition_model`); this module only
drives the env and returns (s, a, s') triples. The same explorer (`context_explorer`, a ManoeuvreDriver)
drives a source's data and a target's context trials, so each model is scored on the behaviour it was fitted
on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from tqdm import tqdm

from carol import Transitions
from offroad_sim.driver import ManoeuvreDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.observation import LATERAL_SPEED, PROPRIOCEPTION, SPEED, WHEEL_SLIP, YAW_RATE

CONTEXT_INPUT_DIMS = PROPRIOCEPTION
"""What the context models read besides the action: the car's proprioception (speed, sideways speed, yaw rate,
sin roll, sin pitch, wheel slip; obs[17:23]). The terrain code is left out, so a model describes how the car
responds to its controls and to gravity on the slope it stands on (roll and pitch), not where it drives: a
geometry it never saw (the rock field) does not count as a different friction."""

CONTEXT_TARGET_DIMS = (SPEED, LATERAL_SPEED, YAW_RATE, WHEEL_SLIP)
"""What the context models predict: the next forward and sideways speed, yaw rate and wheel slip. Friction
bounds each of them (acceleration and braking up to mu g, the slide in a turn, wheel spin at a launch). None
wraps around (the heading error, predicted before, jumps at +-pi and hardly depends on the surface)."""

CONTEXT_HIDDEN = (16, 32, 16)
"""The paper's 4-layer transition MLP {16, 32, 16, out}."""

CONTEXT_NOISE_STD = 0.1
"""Action-noise std of the context explorer (action units)."""


def context_explorer(seed: int, noise_std: float = CONTEXT_NOISE_STD) -> Callable[[np.ndarray], np.ndarray]:
    """The explorer of the context step (sources' data and target trials): a ManoeuvreDriver seeded by `seed`."""
    return ManoeuvreDriver(noise_std=noise_std, seed=seed).act


def collect_episodes(
    env, act: Callable[[np.ndarray], np.ndarray], seeds: list[int], desc: str = "collect", progress: bool = True
) -> tuple[Transitions, list[dict]]:
    """Run one episode per reset seed with `act` and return all (s, a, s') plus each episode's last info."""
    obs_rows, act_rows, next_rows, finals = [], [], [], []
    for seed in tqdm(seeds, desc=desc, leave=False, disable=not progress):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            action = np.asarray(act(obs), dtype=np.float32)
            next_obs, _, terminated, truncated, info = env.step(action)
            if info["physics_diverged"]:
                break  # the last transition is not physical
            obs_rows.append(obs)
            act_rows.append(action)
            next_rows.append(next_obs)
            obs, done = next_obs, terminated or truncated
        finals.append(info)
    data = Transitions(
        np.asarray(obs_rows, np.float32), np.asarray(act_rows, np.float32), np.asarray(next_rows, np.float32)
    )
    return data, finals


def noisy(act: Callable[[np.ndarray], np.ndarray], std: float, seed: int) -> Callable[[np.ndarray], np.ndarray]:
    """`act` with Gaussian action noise of standard deviation `std`, clipped to [-1, 1]."""
    rng = np.random.default_rng(seed)
    return lambda obs: np.clip(np.asarray(act(obs)) + rng.normal(0.0, std, 2), -1.0, 1.0)


def source_context_data(
    terrain: str, friction: float | None, episodes: int, seed: int, progress: bool = True
) -> Transitions:
    """Context data for a source: `episodes` episodes of the context explorer (seeded by `seed`) on the source's
    own terrain preset at its friction (reset seeds seed, seed + 1, ...). Nothing else: as in the paper, a
    source's transition model knows only the task it was trained on, so no target geometry (the rock field)
    reaches it."""
    env = OffroadNavEnv(terrain=terrain, friction=friction)
    return collect_episodes(env, context_explorer(seed), list(range(seed, seed + episodes)), "context data",
                            progress)[0]  # fmt: skip
