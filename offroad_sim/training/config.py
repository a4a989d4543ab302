"""The settings of a PPO training run (no heavy imports: the train CLI validates against them first)."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

from runkit.ppo import PPOHyperparameters

CHECKPOINT = Path("checkpoints") / "latest.zip"
"""Where a run folder keeps its checkpoint (see offroad_sim.training.resume)."""
FINAL_MODEL = "final_model.zip"
"""The finished run's model, in its folder."""


def default_n_envs() -> int:
    """One env process per core."""
    return max(1, os.cpu_count() or 1)


@dataclasses.dataclass(frozen=True)
class PPOConfig(PPOHyperparameters):
    """PPO's hyperparameters and the policy network. A minibatch (batch_size) of None is `default_minibatch` of
    the run's n_steps and n_envs, which the TrainConfig holding this sets (the shipped off-road sources used 256,
    `--batch-size 256`). At ent_coef 0.01 the concrete source learned to climb the ridge on both seeds tried
    (docs/results/offroad.md)."""

    net_arch: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the policy and value networks."""


MINIBATCH_CAP = 1024
"""Largest default PPO minibatch, samples (`default_minibatch`)."""


def default_minibatch(n_steps: int, n_envs: int) -> int:
    """The default PPO minibatch, samples: half of an iteration's n_steps x n_envs (two minibatches per epoch), at
    most MINIBATCH_CAP; 512 at one env process and 1024 at two or more with n_steps 1024. The cap follows a rule
    fixed before the runs (own-terrain success within 3 points of 512's, seed 0, 50 episodes): 1024 met it at
    --n-envs 2 and missed it at --n-envs 1, where it is the whole rollout (docs/scale.md, Training on every
    core)."""
    return max(minibatch_bounds(n_steps, n_envs)[0], min(MINIBATCH_CAP, n_steps * n_envs // 2))


def minibatch_bounds(n_steps: int, n_envs: int) -> tuple[int, int]:
    """(smallest, largest) PPO minibatch, samples: SB3 needs at least 2, and an iteration holds n_steps x n_envs."""
    return 2, n_steps * n_envs


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """Everything a training run's result depends on (config.json of the run folder)."""

    terrain: str
    """Terrain preset to train on."""
    timesteps: int = 200_000
    """Total env steps (a resume may raise it to continue a finished run)."""
    seed: int = 0
    """Seed of PPO and of the envs (env k is seeded seed + k)."""
    n_envs: int = dataclasses.field(default_factory=default_n_envs)
    """Parallel env processes (default one per core)."""
    friction: float | None = None
    """Override of the preset's friction (None: the preset's)."""
    eval_every: int = 25_000
    """Env steps between evaluations."""
    eval_episodes: int = 20
    """Episodes per periodic evaluation (reset seeds offroad_sim.seeds.TRAIN_EVAL + i)."""
    checkpoint_every: int = 25_000
    """Env steps between checkpoints (taken at the first iteration boundary after each multiple)."""
    ppo: PPOConfig = dataclasses.field(default_factory=PPOConfig)
    """PPO's settings; a minibatch of None becomes `default_minibatch(ppo.n_steps, n_envs)` at construction, so
    a `dataclasses.replace` that changes n_envs or ppo.n_steps keeps the minibatch already resolved."""

    def __post_init__(self) -> None:
        """Resolve a default (None) minibatch for this config's n_steps and n_envs."""
        if self.ppo.batch_size is None:
            object.__setattr__(self, "ppo", dataclasses.replace(self.ppo, batch_size=self.minibatch))

    @property
    def minibatch(self) -> int:
        """PPO's minibatch, samples: ppo.batch_size, or for None `default_minibatch(ppo.n_steps, n_envs)`."""
        batch = self.ppo.batch_size
        return default_minibatch(self.ppo.n_steps, self.n_envs) if batch is None else batch

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        ppo = dict(data["ppo"])
        ppo["net_arch"] = tuple(ppo["net_arch"])
        return cls(**{**data, "ppo": PPOConfig(**ppo)})
