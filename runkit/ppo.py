"""PPO's hyperparameters in Stable-Baselines3's names, shared by everything in the project that trains PPO (the
off-road sources and LfS, the CarRacing sources); stdlib only, so settings modules can hold them cheaply."""

from __future__ import annotations

import dataclasses
from typing import Any


@dataclasses.dataclass(frozen=True)
class PPOHyperparameters:
    """PPO's settings apart from the network: the rollout, the update, the Gaussian policy's initial spread."""

    n_steps: int = 1024
    """Env steps per env and rollout (one update per rollout of n_steps x envs)."""
    gamma: float = 0.99
    gae_lambda: float = 0.95
    batch_size: int | None = None
    """Minibatch, samples (None: chosen by the caller from n_steps and the number of envs)."""
    n_epochs: int = 10
    learning_rate: float = 3e-4
    clip_range: float = 0.2
    ent_coef: float = 0.01
    """Entropy bonus."""
    log_std_init: float = -0.5
    """Initial log standard deviation of the Gaussian policy (action units)."""

    def sb3_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of `stable_baselines3.PPO` (log_std_init goes to its policy_kwargs instead);
        ValueError while batch_size is None (the caller's to choose)."""
        if self.batch_size is None:
            raise ValueError("PPO's batch_size is None: choose it (e.g. dataclasses.replace(ppo, batch_size=256))")
        kwargs = {field.name: getattr(self, field.name) for field in dataclasses.fields(PPOHyperparameters)}
        del kwargs["log_std_init"]
        return kwargs
