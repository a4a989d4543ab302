"""Quality-aware context weights: ``w_i ∝ exp(-L_i / T + eta * A_i)``.

Eq. 4's weights say how alike each source's dynamics are to the target's (``L_i``, eq. 3's error); they say
nothing of how well the source drives there. :func:`quality_weights` adds ``eta * A_i``, where ``A_i`` is an
estimate of source i's performance on the target (:func:`source_advantages`: the mean score, e.g. the success
rate, of a few episodes of each source on the target). ``eta = 0`` is plain CARoL, bit for bit;
:func:`choose_eta` picks ``eta`` on training targets. See docs/results/online.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from carol.similarity import DEFAULT_TEMPERATURE, similarity_weights

__all__ = ["ETA_GRID", "EtaChoice", "QualityEvidence", "choose_eta", "quality_weights", "source_advantages"]

ETA_GRID = (0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
"""The etas :func:`choose_eta` tries by default (per unit of advantage; with success rates as advantages,
eta = 4 multiplies the odds of a source that succeeds 0.25 more by e)."""


def quality_weights(
    errors: ArrayLike, advantages: ArrayLike, temperature: float = DEFAULT_TEMPERATURE, eta: float = 0.0
) -> np.ndarray:
    """``softmax(-errors / temperature + eta * advantages)``, float64, summing to 1.

    `errors`: eq. 3 per source (as for :func:`carol.similarity_weights`); `advantages`: each source's
    estimated performance on the target (finite, same length); `eta` >= 0: how much performance counts
    against similarity. With ``eta = 0`` the result is ``similarity_weights(errors, temperature)`` exactly.
    """
    y = np.asarray(errors, dtype=np.float64)
    a = np.asarray(advantages, dtype=np.float64)
    if a.shape != y.shape or not np.all(np.isfinite(a)):
        raise ValueError(f"advantages must be {y.shape[0] if y.ndim == 1 else y.shape} finite numbers, got {a}")
    if not (math.isfinite(eta) and eta >= 0):
        raise ValueError(f"eta must be a non-negative finite number, got {eta}")
    if eta == 0:
        return similarity_weights(y, temperature)
    with np.errstate(over="ignore"):
        shifted = y - (eta * temperature) * a
    if not np.all(np.isfinite(shifted)):
        raise ValueError(f"eta * advantages * temperature overflows float64 (eta={eta}, advantages={a})")
    return similarity_weights(shifted, temperature)


def source_advantages(scores: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Each source's mean score over its quality trials (one row per source, e.g. 0/1 successes of a few
    episodes on the target): the ``A_i`` of :func:`quality_weights`. ValueError for an empty or non-finite row."""
    rows = [np.asarray(row, dtype=np.float64).reshape(-1) for row in scores]
    if not rows or any(len(r) == 0 or not np.all(np.isfinite(r)) for r in rows):
        raise ValueError("every source needs at least one finite quality-trial score")
    return np.array([r.mean() for r in rows])


@dataclass(frozen=True)
class QualityEvidence:
    """What one training target says about the sources: eq. 3's `errors`, the `advantages` estimated from the
    quality trials, and each source's `success` measured on independent episodes (its SK evaluation)."""

    errors: np.ndarray
    advantages: np.ndarray
    success: np.ndarray


@dataclass(frozen=True)
class EtaChoice:
    """The eta :func:`choose_eta` picked and the mean expected success of every eta it tried."""

    eta: float
    scores: dict[float, float]


def choose_eta(
    targets: Mapping[str, QualityEvidence],
    temperature: float = DEFAULT_TEMPERATURE,
    etas: Sequence[float] = ETA_GRID,
) -> EtaChoice:
    """The eta of `etas` whose weights have the highest mean expected success ``sum_i w_i success_i`` over the
    training `targets` (the success of the blend that drives each episode with one source drawn by weight,
    exactly; a proxy for the distilled target); ties (within 1e-12) go to the smallest eta (plain CARoL first)."""
    if not targets or not etas:
        raise ValueError("choose_eta needs at least one training target and one eta")
    scores = {}
    for eta in sorted(float(e) for e in etas):
        expected = [float(quality_weights(t.errors, t.advantages, temperature, eta) @ t.success)
                    for t in targets.values()]  # fmt: skip
        scores[eta] = float(np.mean(expected))
    best = max(scores.values())
    return EtaChoice(min(e for e, s in scores.items() if s >= best - 1e-12), scores)
