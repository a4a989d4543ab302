"""The adaptation methods compared on one code path (carol.adapt_policy): CARoL, CARoL+, PD, LfS, LfS xN and
Algorithm 1 with fixed weights (the weight sweep)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from carol import uniform_weights
from offroad_sim.adaptation.config import AdaptConfig
from runkit.ppo import PPOHyperparameters


@dataclass(frozen=True)
class Method:
    """One adaptation method: how much knowledge and how much RL, on which budget."""

    name: str
    weights: np.ndarray | None
    """Source weights of the knowledge term (None: no knowledge, learning from scratch)."""
    rl_coef: float
    """Weight of the PPO loss (0: pure distillation, as CARoL's Algorithm 1)."""
    budget: int = 1
    """Multiple of the configured episodes (iterations x episodes per iteration)."""
    recipe: PPOHyperparameters | None = None
    """PPO's settings of a method learnt from scratch: rollouts of recipe.n_steps env steps, one update each,
    until the budget's episodes are driven (None: Algorithm 1's iterations of a fixed number of episodes)."""

    @property
    def uses_sources(self) -> bool:
        return self.weights is not None


def fixed_name(weight: float) -> str:
    """The name of Algorithm 1 with the first source's weight fixed at `weight`: 'fixed w=0.3'."""
    return f"fixed w={weight:.1f}"


def fixed_weights(weight: float, n_sources: int) -> np.ndarray:
    """(weight, 1 - weight): the first source's weight fixed, the second gets the rest; ValueError unless there
    are two sources and 0 <= weight <= 1."""
    if n_sources != 2 or not 0.0 <= weight <= 1.0:
        raise ValueError(f"fixed weights need two sources and a weight in [0, 1], got {n_sources} and {weight}")
    return np.array([weight, 1.0 - weight])


def methods(cfg: AdaptConfig, n_sources: int, weights: np.ndarray) -> list[Method]:
    """The methods `cfg` asks for, with CARoL's similarity `weights`: CARoL, CARoL+ (cfg.plus), PD (equal
    weights), LfS (cfg.lfs_recipe), one fixed-weight Algorithm 1 per cfg.fixed_weights, and LfS with
    cfg.lfs_multiplier times the budget (when > 1)."""
    table = [Method("CARoL", weights, 0.0)]
    if cfg.plus:
        table.append(Method("CARoL+", weights, 1.0))
    table += [Method("PD", uniform_weights(n_sources), 0.0), Method("LfS", None, 1.0, recipe=cfg.lfs_recipe)]
    table += [Method(fixed_name(w), fixed_weights(w, n_sources), 0.0) for w in cfg.fixed_weights]
    if cfg.lfs_multiplier > 1:  # last: it costs as much as all the others together
        table.append(Method(f"LfS x{cfg.lfs_multiplier}", None, 1.0, cfg.lfs_multiplier, cfg.lfs_recipe))
    return table
