"""The settings of one held-out adaptation run (no heavy imports: the adapt CLI validates against them first)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from carol.similarity import Reduction, Space
from runkit.ppo import PPOHyperparameters

EXPLORERS = ("manoeuvres", "scripted", "random", "policy")
"""Who drives the context trials (see `AdaptConfig.explorer`)."""
REDUCTIONS = ("sum", "mean", "huber", "median")
"""Eq. 3's reductions over samples: carol.similarity.REDUCTIONS, listed here without importing torch (a test
keeps the two equal)."""


@dataclasses.dataclass(frozen=True)
class AdaptConfig:
    """Everything one adaptation run depends on (the run folder's config.json)."""

    target: str = "rock"
    """Target terrain preset."""
    friction: float | None = None
    """Override of the target's friction (None: the preset's per-episode draw)."""
    explorer: str = "manoeuvres"
    """How context trials are driven: manoeuvres (the context explorer the sources' models were fitted on:
    offroad_sim.driver.ManoeuvreDriver), scripted (pure pursuit at 1.2 m/s + noise), random, policy (first
    source + noise)."""
    explorer_noise: float = 0.1
    """Std of the explorer's action noise."""
    context_trials: int = 320
    """Episodes of target data for the similarity weights, first batch. The paper drives 20 manual trials; a
    fixed 320 here: stopping early when the weights look extreme biases them towards the extreme (measured by
    `python -m offroad_sim.benchmark context-bias` against 1,280 trials)."""
    context_max_trials: int = 320
    """The sequential budget's cap: while some weight's bootstrap 90% interval over the episodes is wider than
    `context_width`, the trials double, up to this many (equal to `context_trials`, the default: a fixed
    budget)."""
    context_width: float = 0.2
    """Stop collecting context trials once every weight's bootstrap 90% interval is at most this wide."""
    weights_file: Path | None = None
    """Weights computed elsewhere (the JSON of `python -m carol weights`, e.g. on a recorded robot dataset): the
    context step reads them instead of driving context trials (None: measure them)."""
    reduction: Reduction = "huber"
    """Eq. 3 over samples: 'huber' (default: robust to the rare huge error of a collision), 'median', 'mean'
    or 'sum' (as written in the paper); see carol.prediction_errors."""
    space: Space = "normalized"
    """Error space of eq. 3: 'normalized' (per-dim variance of the observed change) or 'raw'."""
    temperature: float = 0.1
    """Softmax temperature of eq. 4 on the errors."""
    quality_eta: float = 0.0
    """Quality-aware weights for CARoL and CARoL+ (carol.quality_weights): w_i proportional to
    exp(-L_i / temperature + quality_eta * A_i), A_i source i's success on the target in its quality trials minus
    the sources' mean. 0: plain CARoL (no quality trials)."""
    quality_episodes: int = 10
    """Quality trials per source when quality_eta > 0: the source itself driven on the target, deterministic,
    reset seeds seeds.QUALITY_TRIALS.. (target episodes beyond CARoL's budget: this x the number of sources)."""
    iterations: int = 10
    """Adaptation iterations (the paper: 10)."""
    episodes_per_iteration: int = 8
    """On-policy episodes per iteration (the paper: 8)."""
    net_arch: tuple[int, ...] = (32, 32)
    """Target policy hidden layers (the paper: {32, 32})."""
    learning_rate: float = 1e-3
    """Adam learning rate of the target (the paper: 1e-3)."""
    divergence: str = "kl"
    """D of eq. 5: 'kl' (exact Gaussian KL) or 'softmax' (eq. 6)."""
    plus: bool = True
    """Also run CARoL+ (the PPO loss added)."""
    lfs_multiplier: int = 0
    """Also run LfS with this many times the budget (0: off)."""
    lfs_recipe: PPOHyperparameters = PPOHyperparameters(batch_size=256)
    """PPO's settings of LfS and LfS xN: the shipped sources' recipe (their model cards' "ppo", the network
    aside), so that LfS differs from a source's own training only in the architecture (`net_arch`) and budget."""
    fixed_weights: tuple[float, ...] = ()
    """Also run Algorithm 1 with each of these fixed weights of the first source (the second gets the rest;
    two sources only): the weight sweep, on CARoL's budget and seeds."""
    eval_episodes: int = 50
    """Evaluation episodes per method."""
