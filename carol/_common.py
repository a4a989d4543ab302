"""Shared plumbing of the three adaptation algorithms: CARoL state, episode bookkeeping, metric callbacks."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from tqdm.auto import tqdm

from carol.knowledge import Source, check_sources, validate_weights

#: Receives one metrics dict per iteration (keys: iteration, env_steps, episodes, mean_reward,
#: knowledge_loss, rl_loss); returning False stops training.
MetricsCallback = Callable[[dict[str, float]], "bool | None"]


@dataclass
class CarolState:
    """What CARoL adds to an SB3 algorithm; kept out of the saved zip so it stays a plain SB3 model."""

    sources: list[Source]
    weights: torch.Tensor
    knowledge_coef: float
    rl_coef: float
    train_metrics: dict[str, float] = field(default_factory=dict)

    @property
    def active(self) -> list[tuple[Source, torch.Tensor]]:
        """(source, weight) pairs that contribute (weight > 0 and a non-zero knowledge coefficient)."""
        if self.knowledge_coef == 0:
            return []
        return [(s, w) for s, w in zip(self.sources, self.weights, strict=True) if w > 0]

    def contributing(self) -> tuple[list[Source], torch.Tensor]:
        """The contributing sources and their weights; ValueError when there are none."""
        pairs = self.active
        if not pairs:
            raise ValueError("no source contributes (no sources, all weights zero, or knowledge_coef=0)")
        return [s for s, _ in pairs], torch.stack([w for _, w in pairs])


def make_state(
    sources: Sequence[Source],
    weights: Sequence[float] | np.ndarray | None,
    knowledge_coef: float,
    rl_coef: float,
    observation_space: gym.Space,
    action_space: gym.Space,
    *,
    loading: bool = False,
) -> CarolState:
    """Validate sources against the target's spaces and the weights; freeze the source networks.

    ``loading`` (SB3's ``load`` builds the model without sources): the model continues as plain RL.
    """
    if loading:
        return CarolState([], validate_weights([], 0), 0.0, 1.0)
    sources = list(sources)
    check_sources(sources, observation_space, action_space)
    if weights is None:
        if sources:
            raise ValueError("weights are required when sources are given")
        weights = []
    w = validate_weights(weights, len(sources))
    if knowledge_coef < 0 or rl_coef < 0:
        raise ValueError(f"knowledge_coef and rl_coef must be >= 0, got {knowledge_coef}, {rl_coef}")
    if rl_coef == 0 and (knowledge_coef == 0 or not sources):
        raise ValueError("nothing to learn: set rl_coef > 0 or give sources with knowledge_coef > 0")
    for src in sources:
        src.model.policy.set_training_mode(False)
        src.model.policy.requires_grad_(False)
    return CarolState(sources, w, float(knowledge_coef), float(rl_coef))


class EpisodeTracker:
    """Accumulates per-env rewards and reports the returns of finished episodes."""

    def __init__(self, n_envs: int) -> None:
        self._running = np.zeros(n_envs)
        self._finished: list[float] = []
        self.total_episodes = 0

    def update(self, rewards: np.ndarray, dones: np.ndarray) -> int:
        """Record one vectorised step; return how many episodes it finished."""
        self._running += rewards
        done_idx = np.flatnonzero(dones)
        self._finished.extend(self._running[done_idx].tolist())
        self._running[done_idx] = 0.0
        self.total_episodes += len(done_idx)
        return len(done_idx)

    def pop_returns(self) -> list[float]:
        """Returns of the episodes finished since the last call."""
        out, self._finished = self._finished, []
        return out


def iteration_metrics(
    iteration: int, env_steps: int, tracker: EpisodeTracker, returns: list[float], state: CarolState
) -> dict[str, float]:
    """The metrics dict handed to user callbacks."""
    return {
        "iteration": iteration,
        "env_steps": env_steps,
        "episodes": tracker.total_episodes,
        "mean_reward": float(np.mean(returns)) if returns else math.nan,
        "knowledge_loss": state.train_metrics.get("knowledge_loss", math.nan),
        "rl_loss": state.train_metrics.get("rl_loss", math.nan),
    }


class EpisodeMetricsCallback(BaseCallback):
    """SB3 callback for off-policy learners: one metrics dict per finished episode (an 'iteration')."""

    def __init__(self, state: CarolState, callback: MetricsCallback | None, progress_bar: tqdm) -> None:
        super().__init__()
        self._state, self._user, self._bar = state, callback, progress_bar
        self._tracker: EpisodeTracker | None = None

    def _on_training_start(self) -> None:
        self._tracker = EpisodeTracker(self.training_env.num_envs)

    def _on_step(self) -> bool:
        assert self._tracker is not None
        self._bar.update(self.training_env.num_envs)
        if self._tracker.update(self.locals["rewards"], self.locals["dones"]) == 0:
            return True
        metrics = iteration_metrics(
            self._tracker.total_episodes,
            self.num_timesteps,
            self._tracker,
            self._tracker.pop_returns(),
            self._state,
        )
        self._bar.set_postfix(reward=f"{metrics['mean_reward']:.1f}")
        return self._user is None or self._user(metrics) is not False


class StepTrackerCallback(BaseCallback):
    """SB3 callback feeding rewards/dones of an on-policy rollout into an :class:`EpisodeTracker`."""

    def __init__(self, tracker: EpisodeTracker) -> None:
        super().__init__()
        self._tracker = tracker

    def _on_step(self) -> bool:
        self._tracker.update(self.locals["rewards"], self.locals["dones"])
        return True
