"""Run seeded episodes with any policy-like object and summarise success, roll, pitch and time."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

Policy = Callable[[np.ndarray], np.ndarray]
"""obs (18,) -> action (2,)."""


@dataclass(frozen=True)
class EpisodeResult:
    """One episode's outcome. Angles in degrees (mean of |roll| and |pitch| over the steps), time in s."""

    seed: int
    success: bool
    outcome: str
    steps: int
    time: float
    episode_return: float
    mean_abs_roll: float
    mean_abs_pitch: float
    max_abs_roll: float
    max_abs_pitch: float
    friction: float
    terrain_seed: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def outcome_of(info: dict[str, Any], terminated: bool, truncated: bool) -> str:
    """'success', 'diverged', 'rollover', 'off_map' or 'timeout' from the final step's info."""
    if info["is_success"]:
        return "success"
    if info["physics_diverged"]:
        return "diverged"
    if terminated:
        return "rollover" if info["reward_rollover"] != 0 else "off_map"
    return "timeout"


def run_episode(env, policy: Policy, seed: int) -> EpisodeResult:
    """Run one episode from `env.reset(seed=seed)` with `policy` (obs -> action)."""
    obs, info = env.reset(seed=seed)
    rolls, pitches, total, steps = [], [], 0.0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rolls.append(abs(info["roll"]))
        pitches.append(abs(info["pitch"]))
        total += reward
        steps += 1
    return EpisodeResult(
        seed=seed,
        success=bool(info["is_success"]),
        outcome=outcome_of(info, terminated, truncated),
        steps=steps,
        time=info["sim_time"],
        episode_return=total,
        mean_abs_roll=float(np.mean(rolls)),
        mean_abs_pitch=float(np.mean(pitches)),
        max_abs_roll=float(np.max(rolls)),
        max_abs_pitch=float(np.max(pitches)),
        friction=info["friction"],
        terrain_seed=info["terrain_seed"],
    )


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarise(results: Iterable[EpisodeResult]) -> dict[str, Any]:
    """Success rate with 95% CI, roll and pitch (degrees) mean and std over all steps' episode means,
    time (s) mean and std over successful episodes, and the outcome counts."""
    results = list(results)
    successes = sum(r.success for r in results)
    low, high = wilson_interval(successes, len(results))
    times = [r.time for r in results if r.success]
    outcomes: dict[str, int] = {}
    for r in results:
        outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
    return {
        "episodes": len(results),
        "success_rate": successes / max(len(results), 1),
        "success_ci95": [low, high],
        "roll_mean": float(np.mean([r.mean_abs_roll for r in results])),
        "roll_std": float(np.std([r.mean_abs_roll for r in results])),
        "pitch_mean": float(np.mean([r.mean_abs_pitch for r in results])),
        "pitch_std": float(np.std([r.mean_abs_pitch for r in results])),
        "time_mean": float(np.mean(times)) if times else float("nan"),
        "time_std": float(np.std(times)) if times else float("nan"),
        "outcomes": outcomes,
    }
