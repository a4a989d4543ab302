"""The adaptation methods compared on one code path (carol.adapt_policy): CARoL, CARoL+, PD, LfS."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from carol import uniform_weights
from offroad_sim.adaptation.config import AdaptConfig


@dataclass(frozen=True)
class Method:
    """One adaptation method: how much knowledge and how much RL, on which budget."""

    name: str
    weights: np.ndarray | None
    """Source weights of the knowledge term (None: no knowledge, learning from scratch)."""
    rl_coef: float
    """Weight of the PPO loss (0: pure distillation, as CARoL's Algorithm 1)."""
    budget: int = 1
    """Multiple of the configured iterations."""

    @property
    def uses_sources(self) -> bool:
        return self.weights is not None


def methods(cfg: AdaptConfig, n_sources: int, weights: np.ndarray) -> list[Method]:
    """The methods `cfg` asks for, with CARoL's similarity `weights`: CARoL, CARoL+ (cfg.plus), PD (equal
    weights), LfS, and LfS with cfg.lfs_multiplier times the budget (when > 1)."""
    table = [Method("CARoL", weights, 0.0)]
    if cfg.plus:
        table.append(Method("CARoL+", weights, 1.0))
    table += [Method("PD", uniform_weights(n_sources), 0.0), Method("LfS", None, 1.0)]
    if cfg.lfs_multiplier > 1:
        table.append(Method(f"LfS x{cfg.lfs_multiplier}", None, 1.0, budget=cfg.lfs_multiplier))
    return table
