"""Transition data for CARoL's context models, collected on OffroadNav (the off-road side of step 1).

The fitting itself is generic and lives in carol/ (`carol.fit_transition_model`); this module only
drives the env and returns (s, a, s') triples.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from tqdm import tqdm

from carol import Transitions
from offroad_sim.driver import ScriptedDriver
from offroad_sim.observation import HEADING_ERROR, SPEED

CONTEXT_TARGET_DIMS = (HEADING_ERROR, SPEED)
"""What the context models predict: heading error and speed (obs[16], obs[17]), the vehicle's own
dynamics, which tire-terrain friction shapes. The terrain code (obs[0:16]) is an input but not a target:
its change says where the car drove on a map, not how the surface responds (the paper's CarRacing models
likewise predict only speed and gyro)."""

CONTEXT_HIDDEN = (16, 32, 16)
"""The paper's 4-layer transition MLP {16, 32, 16, out}."""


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
    env,
    policy_act: Callable[[np.ndarray], np.ndarray] | None,
    episodes: int,
    seed: int,
    noise_std: float = 0.3,
    progress: bool = True,
) -> Transitions:
    """Context data for a source: half the episodes with the trained policy plus exploration noise, half
    with the noisy scripted driver, so the model also covers states the policy avoids. Reset seeds are
    seed, seed + 1, ...; with no policy, all episodes use the driver."""
    seeds = list(range(seed, seed + episodes))
    driver = ScriptedDriver(noise_std=noise_std, seed=seed)
    if policy_act is None:
        return collect_episodes(env, driver.act, seeds, "context (driver)", progress)[0]
    half = episodes // 2
    a, _ = collect_episodes(env, noisy(policy_act, noise_std, seed), seeds[:half], "context (policy)", progress)
    b, _ = collect_episodes(env, driver.act, seeds[half:], "context (driver)", progress)
    return Transitions(
        np.concatenate([a.obs, b.obs]), np.concatenate([a.actions, b.actions]), np.concatenate([a.next_obs, b.next_obs])
    )
