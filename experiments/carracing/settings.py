"""The CarRacing experiment's settings and defaults, with no heavy import: `python -m experiments.carracing`
parses and checks its arguments against them before torch and SB3 load (`--help` and a refusal stay fast)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

#: The observation dims of (speed, gyroscope) in the feature observation (env.FEATURE_NAMES): the transition
#: models' state, as in the paper (a test keeps them equal to the names' places).
SPEED_GYRO_DIMS = (0, 3)
#: Eq. 3's reduction over samples (carol.prediction_errors).
REDUCTION: Final = "huber"
#: Eq. 4's temperature on Huber, normalised errors.
TEMPERATURE = 0.05
#: Explorer env steps of context collected on each target (a few episodes).
CONTEXT_STEPS = 3000
#: Context seeds of the weights table.
CONTEXT_SEEDS = 10
#: First reset seed of the model cards' own-friction evaluation episodes.
EVAL_SEED = 10_000


@dataclass(frozen=True)
class SourceSettings:
    """Hyperparameters of one PPO source on the feature observation (SB3 PPO, Adam; gamma 0.99 as in the
    paper). n_steps is per env; one update uses n_envs * n_steps env steps."""

    timesteps: int
    seed: int = 0
    n_envs: int = 8
    n_steps: int = 256
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -1.0  # initial log std of the Gaussian actions
    net: tuple[int, ...] = (128, 128)  # actor and critic hidden layers (tanh)
    checkpoint_every: int = 40_960  # env steps between checkpoints (a multiple of n_envs * n_steps)
    eval_episodes: int = 20
    transition_steps: int = 20_000  # explorer env steps of data for the transition model
    transition_epochs: int = 60

    def __post_init__(self) -> None:
        object.__setattr__(self, "net", tuple(self.net))  # a model card stores it as a list
