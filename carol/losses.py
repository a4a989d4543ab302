"""CARoL loss terms (paper eqs. 5-10) as pure functions of tensors and SB3 distributions."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal, TypeVar

import torch
from stable_baselines3.common.distributions import (
    CategoricalDistribution,
    DiagGaussianDistribution,
    Distribution,
    kl_divergence,
)
from torch.nn import functional as F

__all__ = [
    "action_divergence",
    "policy_divergence",
    "weighted_action_loss",
    "weighted_bootstrap_target",
    "weighted_critic_loss",
    "weighted_policy_loss",
]

Divergence = Literal["kl", "softmax"]
ActionDivergence = Literal["mse", "softmax"]

_T = TypeVar("_T")


def policy_divergence(
    source: Distribution, target: Distribution, *, kind: Divergence = "kl", temperature: float = 1.0
) -> torch.Tensor:
    """Per-state D(pi_i(s), pi_g(s)), shape (N,).

    ``kind="kl"``: exact KL(pi_i || pi_g) of the SB3 distributions (per-dimension KL summed for diagonal
    Gaussians). ``kind="softmax"``: eq. 6 as written, ``sum Phi(o_i / T) ln(Phi(o_i / T) / Phi(o_g))`` on
    the action outputs ``o`` (logits for categorical policies, mean actions for Gaussian ones).
    """
    if kind == "kl":
        kl = kl_divergence(source, target)
        return kl.sum(dim=-1) if kl.ndim > 1 else kl
    if kind == "softmax":
        return _softmax_divergence(_action_outputs(source), _action_outputs(target), temperature)
    raise ValueError(f"kind must be 'kl' or 'softmax', got {kind!r}")


def action_divergence(
    source_actions: torch.Tensor,
    target_actions: torch.Tensor,
    *,
    kind: ActionDivergence = "mse",
    temperature: float = 1.0,
) -> torch.Tensor:
    """Per-state D between deterministic actions, shape (N,).

    ``"mse"``: squared Euclidean distance (the KL between equal-variance Gaussians around the two actions,
    up to a constant factor). ``"softmax"``: eq. 6 applied to the action vectors.
    """
    if kind == "mse":
        return ((source_actions - target_actions) ** 2).sum(dim=-1)
    if kind == "softmax":
        return _softmax_divergence(source_actions, target_actions, temperature)
    raise ValueError(f"kind must be 'mse' or 'softmax', got {kind!r}")


def weighted_policy_loss(
    sources: Sequence[Distribution],
    target: Distribution,
    weights: torch.Tensor,
    *,
    kind: Divergence = "kl",
    temperature: float = 1.0,
) -> torch.Tensor:
    """L_P of eq. 5 averaged over states: ``mean_s sum_i w_i D(pi_i(s), pi_g(s))``."""
    return _weighted_sum(
        weights, sources, lambda src: policy_divergence(src, target, kind=kind, temperature=temperature)
    ).mean()


def weighted_action_loss(
    source_actions: Sequence[torch.Tensor],
    target_actions: torch.Tensor,
    weights: torch.Tensor,
    *,
    kind: ActionDivergence = "mse",
    temperature: float = 1.0,
) -> torch.Tensor:
    """L_P of eq. 5 for deterministic actors, averaged over states."""
    return _weighted_sum(
        weights, source_actions, lambda a: action_divergence(a, target_actions, kind=kind, temperature=temperature)
    ).mean()


def weighted_critic_loss(source_q_values: Sequence[torch.Tensor], weights: torch.Tensor) -> torch.Tensor:
    """L_C of eq. 9 averaged over states: ``-mean_s sum_i w_i Q_i(s, pi_g(s))``."""
    return -_weighted_sum(weights, source_q_values, lambda q: q.reshape(-1)).mean()


def weighted_bootstrap_target(
    rewards: torch.Tensor,
    dones: torch.Tensor,
    source_next_q_values: Sequence[torch.Tensor],
    weights: torch.Tensor,
    discounts: float | torch.Tensor,
) -> torch.Tensor:
    """Eqs. 7-8 target ``r + gamma (1 - done) sum_i w_i Q_i(s', argmax_a' Q_i(s', a'))``, shape (N, 1).

    ``source_next_q_values[i]`` holds ``Q_i(s', .)`` for every action, shape (N, n_actions).
    """
    q_next = _weighted_sum(weights, source_next_q_values, lambda q: q.max(dim=1).values)
    return rewards.reshape(-1, 1) + (1 - dones.reshape(-1, 1)) * discounts * q_next.reshape(-1, 1)


def _action_outputs(dist: Distribution) -> torch.Tensor:
    if isinstance(dist, CategoricalDistribution):
        return dist.distribution.logits
    if isinstance(dist, DiagGaussianDistribution):
        return dist.distribution.mean
    raise TypeError(f"softmax divergence supports categorical and diagonal Gaussian policies, not {type(dist)}")


def _softmax_divergence(source_out: torch.Tensor, target_out: torch.Tensor, temperature: float) -> torch.Tensor:
    if source_out.shape[-1] < 2:
        raise ValueError("the eq. 6 softmax divergence over one action output is identically zero; use kind='kl'/'mse'")
    if temperature <= 0:
        raise ValueError(f"temperature must be positive, got {temperature}")
    p_log = F.log_softmax(source_out / temperature, dim=-1)
    return (p_log.exp() * (p_log - F.log_softmax(target_out, dim=-1))).sum(dim=-1)


def _weighted_sum(weights: torch.Tensor, items: Sequence[_T], term: Callable[[_T], torch.Tensor]) -> torch.Tensor:
    """``sum_i w_i term(items[i])``, after checking there is one weight per item (at least one item)."""
    if not items:
        raise ValueError("a weighted loss needs at least one source")
    if weights.shape != (len(items),):
        raise ValueError(f"expected {len(items)} weights, got shape {tuple(weights.shape)}")
    first, *rest = (w * term(item) for w, item in zip(weights, items, strict=True))
    return sum(rest, first)
