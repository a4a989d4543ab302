"""The LunarLander experiment's settings and defaults, with no heavy import: `python -m experiments.lunarlander`
parses and checks its arguments against them before torch and SB3 load (`--help` and a refusal stay fast)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Literal

Algorithm = Literal["td3", "dqn"]

#: Eq. 3's reductions over samples: carol.similarity.REDUCTIONS, listed here without importing torch (a test
#: keeps the two equal).
REDUCTIONS = ("sum", "mean", "huber", "median")
#: Eq. 3's reduction over samples (carol.prediction_errors): Huber, as in the off-road benchmark, so that the
#: few steps with a large, nearly unpredictable velocity jump (an engine's random dispersion at its extreme, a
#: contact the free-flight filter leaves at an episode's edge) cannot carry a source's mean error.
REDUCTION: Final = "huber"
#: Similarity temperature of eq. 4 on Huber, normalised errors, per source family: the value `calibrate` chooses
#: for the shipped sources (weights_study.choose_temperature: the largest of its grid at which every held-out
#: calibration task next to a source task gives that source >= 0.9;
#: benchmarks/results/lunarlander/weights/calibrate_ALGORITHM.json). It is chosen on the calibration tasks, not
#: on the targets a..j that the sanity check judges, and changes when a source's transition model does.
TEMPERATURES: dict[str, float] = {"td3": 0.01, "dqn": 0.05}
#: First reset seed of the SK matrix's episodes (`sk`'s default --seed): SK_SEED, SK_SEED + 1, ... on every
#: target, for every source (paired), apart from the model cards' 10,000.. and the adaptation's evaluations
#: (20,000.., 30,000..).
SK_SEED = 40_000

#: Env steps of context collected on each target (uniform random actions; about 30 short episodes).
CONTEXT_STEPS = 3000

#: The paper's source network (actor and critic / Q-network hidden layers), Sec. V-B.
SOURCE_NET = (96, 192, 96)


@dataclass(frozen=True)
class SourceSettings:
    """Hyperparameters of one source run. The defaults are the "paper" recipe (paper: AdamW, lr 4e-4,
    gamma 0.98, the {96, 192, 96} network; the rest chosen for the budget); `recipe_settings` gives the
    others. train_freq counts env steps, or episodes with train_freq_unit "episode"; gradient_steps -1: as
    many gradient steps as env steps collected since the last training."""

    algorithm: Algorithm
    timesteps: int
    seed: int = 0
    learning_rate: float = 4e-4
    gamma: float = 0.98
    batch_size: int = 128
    train_freq: int = 2
    gradient_steps: int = 1
    learning_starts: int = 5000
    buffer_size: int = 200_000
    exploration_std: float = 0.1  # TD3 Gaussian action noise, action units
    exploration_fraction: float = 0.12  # DQN epsilon schedule
    exploration_final_eps: float = 0.05
    target_update_interval: int = 250  # DQN
    transition_steps: int = 20_000
    transition_epochs: int = 60
    eval_episodes: int = 100
    net: tuple[int, ...] = SOURCE_NET
    optimizer: Literal["adamw", "adam"] = "adamw"
    train_freq_unit: Literal["step", "episode"] = "step"
    checkpoint_every: int = 25_000  # env steps between checkpoints (experiments.lunarlander.checkpoints)
    curve_every: int = 25_000  # env steps between the learning curve's evaluations (0: none)
    curve_episodes: int = 20  # deterministic episodes per evaluation of the learning curve
    keep_best: bool = False  # ship the learning curve's best point (solved fraction, then mean), not the last

    def __post_init__(self) -> None:
        object.__setattr__(self, "net", tuple(self.net))  # a model card stores it as a list


#: (rl_coef, knowledge_coef, weights) of each method; "context" = the target's context weights. MAML is LfS's
#: learner started from the meta-initialisation.
METHODS: dict[str, tuple[float, float, str | None]] = {
    "CARoL": (0.0, 1.0, "context"),
    "CARoL+": (1.0, 1.0, "context"),
    "PD": (0.0, 1.0, "uniform"),
    "LfS": (1.0, 0.0, None),
    "MAML": (1.0, 0.0, None),
}


@dataclass(frozen=True)
class AdaptSettings:
    """One adaptation run's budget and learner settings (paper: AdamW, lr 4e-4, gamma 0.98, {48, 96, 48})."""

    timesteps: int = 8_000
    eval_every: int = 1_000
    eval_episodes: int = 3
    final_eval_episodes: int = 10
    learning_rate: float = 4e-4
    gamma: float = 0.98
    batch_size: int = 128
    train_freq: int = 2
    learning_starts: int = 1_000
    exploration_std: float = 0.1  # TD3
    exploration_fraction: float = 0.1  # DQN
    exploration_final_eps: float = 0.05  # DQN
    target_update_interval: int = 250  # DQN
    beta: float = 1.0  # Algorithm 3, the paper's LunarLander setting
    maml_iterations: int = 20  # Reptile iterations over the source tasks (MAML's meta-training)
    maml_inner_timesteps: int = 4_000  # env steps per iteration, on one source task
    maml_meta_step: float = 0.1  # initial outer step, annealed linearly to 0
