"""The adaptation methods compared on one code path (carol.adapt_policy): CARoL, CARoL+, PD, LfS, the oracle."""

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


def oracle_weights(source_frictions: list[float], target_friction: float) -> np.ndarray:
    """The weights a context step would give if it knew the friction: linear in friction between the two
    sources whose frictions bracket `target_friction` (1 on a source's own friction, 0.5 / 0.5 halfway), all on
    the nearest source outside their range. Frictions are dimensionless; sources may come in any order."""
    mu = np.asarray(source_frictions, dtype=np.float64)
    if mu.ndim != 1 or len(mu) == 0 or len(set(mu.tolist())) != len(mu):
        raise ValueError(f"need distinct source frictions, got {source_frictions}")
    order = np.argsort(mu)
    weights = np.zeros(len(mu))
    position = np.interp(target_friction, mu[order], np.arange(len(mu)))  # fractional index among sorted sources
    low = int(np.floor(position))
    high = min(low + 1, len(mu) - 1)
    weights[order[high]] += position - low
    weights[order[low]] += 1.0 - (position - low)
    return weights


def methods(cfg: AdaptConfig, n_sources: int, weights: np.ndarray, oracle: np.ndarray | None = None) -> list[Method]:
    """The methods `cfg` asks for, with CARoL's similarity `weights`: CARoL, CARoL+ (cfg.plus), PD (equal
    weights), LfS, the oracle (cfg.oracle, with the `oracle` weights from the true friction, when given), and
    LfS with cfg.lfs_multiplier times the budget (when > 1)."""
    table = [Method("CARoL", weights, 0.0)]
    if cfg.plus:
        table.append(Method("CARoL+", weights, 1.0))
    table += [Method("PD", uniform_weights(n_sources), 0.0), Method("LfS", None, 1.0)]
    if cfg.oracle and oracle is not None:
        table.append(Method("Oracle", np.asarray(oracle, dtype=np.float64), 0.0))
    if cfg.lfs_multiplier > 1:  # last: it costs as much as all the others together
        table.append(Method(f"LfS x{cfg.lfs_multiplier}", None, 1.0, budget=cfg.lfs_multiplier))
    return table
