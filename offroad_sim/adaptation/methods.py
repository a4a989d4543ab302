"""The adaptation methods compared on one code path (carol.adapt_policy): CARoL, CARoL+, PD, LfS and
friction-linear weights."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from carol import uniform_weights
from offroad_sim.adaptation.config import AdaptConfig

FRICTION_LINEAR = "Friction-linear"
"""The method distilling the sources with `friction_linear_weights` (told the target's true friction)."""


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


def friction_linear_weights(source_frictions: list[float], target_friction: float) -> np.ndarray:
    """Weights linear in friction between the two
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


def methods(
    cfg: AdaptConfig, n_sources: int, weights: np.ndarray, friction_linear: np.ndarray | None = None
) -> list[Method]:
    """The methods `cfg` asks for, with CARoL's similarity `weights`: CARoL, CARoL+ (cfg.plus), PD (equal
    weights), LfS, FRICTION_LINEAR (cfg.friction_linear, with the `friction_linear` weights, when given), and
    LfS with cfg.lfs_multiplier times the budget (when > 1)."""
    table = [Method("CARoL", weights, 0.0)]
    if cfg.plus:
        table.append(Method("CARoL+", weights, 1.0))
    table += [Method("PD", uniform_weights(n_sources), 0.0), Method("LfS", None, 1.0)]
    if cfg.friction_linear and friction_linear is not None:
        table.append(Method(FRICTION_LINEAR, np.asarray(friction_linear, dtype=np.float64), 0.0))
    if cfg.lfs_multiplier > 1:  # last: it costs as much as all the others together
        table.append(Method(f"LfS x{cfg.lfs_multiplier}", None, 1.0, budget=cfg.lfs_multiplier))
    return table


def friction_linear_for(cfg: AdaptConfig, folders: list[Path]) -> np.ndarray | None:
    """`friction_linear_weights` for the target of `cfg` (its friction, or the middle of the preset's range) from
    the frictions in the model cards of the sources in `folders`; None when cfg.friction_linear is off or a card
    gives no friction."""
    from offroad_sim.sources.loading import source_friction
    from terrains import PRESETS

    frictions = [source_friction(folder) for folder in folders]
    if not cfg.friction_linear or any(f is None for f in frictions):
        return None
    target = cfg.friction if cfg.friction is not None else sum(PRESETS[cfg.target].friction_range) / 2
    return friction_linear_weights(frictions, target)
