"""The CarRacing experiment's settings and defaults, with no heavy import: `python -m experiments.carracing`
parses and checks its arguments against them before torch and SB3 load (`--help` and a refusal stay fast)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Final

from runkit.ppo import PPOHyperparameters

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
#: Where the shipped sources live (SOURCES/T1..T3).
DEFAULT_SOURCES = Path("policies/carracing")
#: First reset seed of the model cards' own-friction evaluation episodes.
EVAL_SEED = 10_000


#: The sources' PPO recipe on the feature observation (SB3 PPO, Adam; gamma 0.99 as in the paper): 8 envs x
#: 256 steps per update, no entropy bonus, a narrow initial spread (log std -1).
SOURCE_PPO = PPOHyperparameters(n_steps=256, batch_size=256, ent_coef=0.0, log_std_init=-1.0)


@dataclass(frozen=True)
class SourceSettings:
    """Settings of one PPO source on the feature observation: the budget, the recipe, the network, the data of
    its transition model."""

    timesteps: int
    seed: int = 0
    n_envs: int = 8
    ppo: PPOHyperparameters = SOURCE_PPO
    net: tuple[int, ...] = (128, 128)  # actor and critic hidden layers (tanh)
    checkpoint_every: int = 40_960  # env steps between checkpoints (a multiple of n_envs * ppo.n_steps)
    eval_episodes: int = 20
    transition_steps: int = 20_000  # explorer env steps of data for the transition model
    transition_epochs: int = 60

    def __post_init__(self) -> None:
        object.__setattr__(self, "net", tuple(self.net))  # a model card stores it as a list
