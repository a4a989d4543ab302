"""Per-iteration metrics of the adaptation algorithms: episode bookkeeping and the SB3 callbacks that report it."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from tqdm.auto import tqdm


class LossSource(Protocol):
    """Where the last update's losses are read from (carol.algorithm.CarolState is one)."""

    train_metrics: dict[str, float]


__all__ = [
    "EpisodeMetricsCallback",
    "EpisodeTracker",
    "MetricsCallback",
    "StepTrackerCallback",
    "iteration_metrics",
]

#: Receives one metrics dict per iteration (keys: iteration, env_steps, episodes, mean_reward,
#: knowledge_loss, rl_loss, and the target's own loss terms, e.g. CarolTD3's action_loss and
#: source_critic_loss); returning False stops training.
MetricsCallback = Callable[[dict[str, float]], "bool | None"]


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
    iteration: int, env_steps: int, tracker: EpisodeTracker, returns: list[float], state: LossSource
) -> dict[str, float]:
    """The metrics dict handed to user callbacks."""
    return {
        "iteration": iteration,
        "env_steps": env_steps,
        "episodes": tracker.total_episodes,
        "mean_reward": float(np.mean(returns)) if returns else math.nan,
        "knowledge_loss": state.train_metrics.get("knowledge_loss", math.nan),
        "rl_loss": state.train_metrics.get("rl_loss", math.nan),
        **{k: v for k, v in state.train_metrics.items() if k not in ("knowledge_loss", "rl_loss")},
    }


class EpisodeMetricsCallback(BaseCallback):
    """SB3 callback for off-policy learners: one metrics dict per finished episode (an 'iteration')."""

    def __init__(self, state: LossSource, callback: MetricsCallback | None, progress_bar: tqdm) -> None:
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
