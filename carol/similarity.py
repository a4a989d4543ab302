"""Contextual similarity (paper eqs. 3-4): source transition-model errors on target data -> weights."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import torch

from carol.data import Transitions
from carol.transition import TransitionModel

__all__ = [
    "DEFAULT_TEMPERATURE",
    "HUBER_DELTA",
    "REDUCTIONS",
    "context_weights",
    "prediction_errors",
    "similarity_weights",
    "weight_interval",
]

Reduction = Literal["sum", "mean", "huber", "median"]
REDUCTIONS = ("sum", "mean", "huber", "median")
HUBER_DELTA = 1.0
"""Root-mean-square error per predicted dim beyond which ``reduction="huber"`` grows linearly (in the
normalised space: the spread of the observed change itself)."""
Space = Literal["raw", "normalized"]
DEFAULT_TEMPERATURE = 0.1
"""Eq. 4's softmax temperature wherever carol takes one: with mean-reduced, normalised errors (the defaults) it
gives > 0.99 to a source on its own data and about 0.5/0.5 between two sources (Pendulum g = 5 vs 15, tested);
the value every project command uses. Eq. 4 as written is ``temperature=1`` on sum-reduced errors."""


def prediction_errors(
    models: Sequence[TransitionModel],
    transitions: Transitions | tuple[np.ndarray, np.ndarray, np.ndarray],
    *,
    reduction: Reduction = "mean",
    space: Space = "normalized",
) -> np.ndarray:
    """Y_i of eq. 3 for each source model on target transitions, shape (n_models,).

    Per sample: squared prediction error of s' summed over the predicted dims, e = ||f(s, a) - s'||^2.
    ``reduction="sum"`` sums e over samples as eq. 3 is written (weights then sharpen with the sample
    count); ``"mean"`` averages (independent of the sample count). Both let a few large errors (a wheel
    caught on a rock, a collision) carry most of the total. The robust forms: ``"huber"`` averages
    n rho(sqrt(e / n)) over samples, n = len(target_dims), rho(r) = r^2 for r <= HUBER_DELTA and
    2 HUBER_DELTA r - HUBER_DELTA^2 beyond (equal to ``"mean"`` when every sample's per-dim RMS error is
    within HUBER_DELTA, linear in the error for outliers); ``"median"`` takes the median of e.
    ``space="raw"`` measures error in the observation's own units (as written); ``"normalized"`` divides
    each dim by the variance of the observed change s' - s over these transitions, a scale shared by all
    sources, so no dimension dominates by its units and an error of len(target_dims) (1.0 per predicted
    dim) means "as bad as predicting the average change".
    """
    data = _checked(models, transitions, reduction, space)
    return _errors(*_predictions(models, data), reduction, space, len(models[0].target_dims))


def weight_interval(
    models: Sequence[TransitionModel],
    transitions: Transitions | tuple[np.ndarray, np.ndarray, np.ndarray],
    episode_lengths: Sequence[int] | None = None,
    *,
    reduction: Reduction = "mean",
    space: Space = "normalized",
    temperature: float = DEFAULT_TEMPERATURE,
    level: float = 0.9,
    resamples: int = 200,
    seed: int = 0,
) -> np.ndarray:
    """Percentile-bootstrap interval at `level` of each model's eq. 4 weight, shape (n_models, 2): the target
    episodes (consecutive runs of `episode_lengths` transitions, summing to len(transitions); None: the
    transitions' own ``episode_lengths``) are resampled with replacement and eqs. 3-4 recomputed on each
    resample, the normalising scale included. It estimates how much the weights would move with other trials of
    the same number on the same target (how far the context data have determined them). Deterministic for a
    fixed `seed`. ValueError when no episode boundaries are known."""
    data = _checked(models, transitions, reduction, space)
    if episode_lengths is None:
        episode_lengths = data.episode_lengths
        if episode_lengths is None:
            raise ValueError("weight_interval needs episode_lengths: the transitions carry no episode boundaries")
    lengths = np.asarray(episode_lengths, dtype=np.int64)
    if lengths.ndim != 1 or len(lengths) == 0 or np.any(lengths < 1) or lengths.sum() != len(data):
        raise ValueError(
            f"episode_lengths must be positive and sum to the {len(data)} transitions, got {lengths.sum()}"
        )
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    if resamples < 1:
        raise ValueError(f"resamples must be positive, got {resamples}")
    predicted, true_next, change = _predictions(models, data)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    rng = np.random.default_rng(seed)
    weights = np.empty((resamples, len(models)))
    for k in range(resamples):
        picked = rng.integers(0, len(lengths), len(lengths))
        index = torch.as_tensor(np.concatenate([np.arange(starts[e], starts[e] + lengths[e]) for e in picked]))
        errors = _errors(predicted[:, index], true_next[index], change[index], reduction, space, true_next.shape[1])
        weights[k] = similarity_weights(errors, temperature)
    tail = (1 - level) / 2
    return np.quantile(weights, [tail, 1 - tail], axis=0).T


def _checked(
    models: Sequence[TransitionModel],
    transitions: Transitions | tuple[np.ndarray, np.ndarray, np.ndarray],
    reduction: str,
    space: str,
) -> Transitions:
    """The transitions as a non-empty Transitions, after checking the models and options (ValueError)."""
    if not models:
        raise ValueError("prediction_errors needs at least one model")
    if reduction not in REDUCTIONS:
        raise ValueError(f"reduction must be one of {', '.join(map(repr, REDUCTIONS))}, got {reduction!r}")
    if space not in ("raw", "normalized"):
        raise ValueError(f"space must be 'raw' or 'normalized', got {space!r}")
    dims = models[0].target_dims
    if any(m.target_dims != dims for m in models):
        raise ValueError("all transition models must predict the same target_dims to be comparable")
    data = Transitions.coerce(transitions)
    if len(data) == 0:
        raise ValueError("prediction_errors needs at least one transition")
    return data


def _predictions(
    models: Sequence[TransitionModel], data: Transitions
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Each model's prediction of the target dims of s' (n_models, N, n_dims), the true s' there (N, n_dims)
    and the observed change s' - s of those dims (N, n_dims)."""
    dims = list(models[0].target_dims)
    obs = torch.as_tensor(np.asarray(data.obs, dtype=np.float32)).reshape(len(data), -1)
    nxt = torch.as_tensor(np.asarray(data.next_obs, dtype=np.float32)).reshape(obs.shape)
    actions = torch.as_tensor(np.asarray(data.actions))
    with torch.no_grad():
        predicted = torch.stack([model(obs, actions) for model in models])
    return predicted, nxt[:, dims], nxt[:, dims] - obs[:, dims]


def _errors(
    predicted: torch.Tensor,
    true_next: torch.Tensor,
    change: torch.Tensor,
    reduction: Reduction,
    space: Space,
    n_dims: int,
) -> np.ndarray:
    """Eq. 3 per model from `_predictions`' tensors (see `prediction_errors`)."""
    if space == "normalized":
        var = change.var(0, unbiased=False)
        scale = torch.where(var < 1e-12, torch.ones_like(var), var)
    else:
        scale = torch.ones(n_dims)
    errors = [_reduce((((p - true_next) ** 2) / scale).sum(1).double(), reduction, n_dims) for p in predicted]
    return torch.stack(errors).numpy()


def _reduce(per_sample: torch.Tensor, reduction: Reduction, n_dims: int) -> torch.Tensor:
    """Eq. 3's reduction over samples of the per-sample squared errors over `n_dims` dims (see
    `prediction_errors`)."""
    if reduction == "sum":
        return per_sample.sum()
    if reduction == "mean":
        return per_sample.mean()
    if reduction == "median":
        return per_sample.quantile(0.5)
    per_dim = per_sample / n_dims
    rms = per_dim.sqrt()
    return n_dims * torch.where(rms <= HUBER_DELTA, per_dim, 2 * HUBER_DELTA * rms - HUBER_DELTA**2).mean()


def similarity_weights(errors: Sequence[float] | np.ndarray, temperature: float = DEFAULT_TEMPERATURE) -> np.ndarray:
    """Eq. 4 with a temperature: ``softmax(-Y / temperature)``, computed stably (max-shifted, float64).

    ``temperature=1`` is eq. 4 as written; the default is :data:`DEFAULT_TEMPERATURE`. Mean-reduced errors
    with temperature ``1/m`` equal sum-reduced errors over ``m`` samples with temperature 1.
    """
    y = np.asarray(errors, dtype=np.float64)
    if y.ndim != 1 or y.size == 0:
        raise ValueError(f"errors must be a non-empty 1-D sequence, got shape {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError(f"errors must be finite, got {y}")
    if not (np.isfinite(temperature) and temperature > 0):
        raise ValueError(f"temperature must be a positive finite number, got {temperature}")
    logits = -y / temperature
    z = np.exp(logits - logits.max())
    return z / z.sum()


def context_weights(
    models: Sequence[TransitionModel],
    transitions: Transitions | tuple[np.ndarray, np.ndarray, np.ndarray],
    *,
    reduction: Reduction = "mean",
    space: Space = "normalized",
    temperature: float = DEFAULT_TEMPERATURE,
) -> np.ndarray:
    """:func:`prediction_errors` followed by :func:`similarity_weights`."""
    return similarity_weights(prediction_errors(models, transitions, reduction=reduction, space=space), temperature)
