"""Online context: eq. 3-4 weights that follow the target's transitions as they stream in.

:class:`OnlineWeights` keeps, per source, an exponentially forgotten mean of the per-transition squared
prediction error of its transition model (run in numpy) and gives ``softmax(-mean / temperature)``;
:class:`MixturePolicy` acts with Algorithm 1's mixture of the sources under the current weights;
:class:`OnlineWeightsWrapper` feeds an env's own transitions to an :class:`OnlineWeights`. See
docs/carol_online.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import ArrayLike
from stable_baselines3 import DQN
from stable_baselines3.common.policies import ActorCriticPolicy

from carol.data import Transitions
from carol.knowledge import Source, deterministic_action
from carol.transition import TransitionModel

__all__ = [
    "INFO_KEY",
    "MAX_ERROR",
    "MixturePolicy",
    "OnlineWeights",
    "OnlineWeightsWrapper",
    "change_variance",
    "source_change_variance",
]

INFO_KEY = "carol_weights"
"""The ``info`` key under which :class:`OnlineWeightsWrapper` reports the weights after each step."""
MAX_ERROR = 1e300
"""Largest per-transition error counted (larger ones, up to an overflow to inf, count as this), so every
forgotten mean, a convex combination of counted errors, stays finite."""


@dataclass(frozen=True)
class _StackedMLPs:
    """Several :class:`TransitionModel` s as one float64 numpy network on the rows ``v = [s, a, s', 1]`` (a
    one-hot for discrete actions), copied once. Each layer is one matrix: the models' (block-diagonal) weights
    with the bias as the row that the trailing 1 reads, and a column that carries the 1 on; ReLU between
    layers; the input and output normalisation are folded into the first and last layer. A model with
    fewer layers carries ``[y, -y]`` through identity blocks and recovers ``y = relu(y) - relu(-y)`` at the
    end (exact). ``truth`` maps ``v`` to what each model's output is compared with (``s'`` on
    ``target_dims``, less ``s`` there for ``predict_delta`` models, whose net predicts the change);
    ``inv_scale`` (n_target,) weighs each predicted dim's squared error."""

    layers: tuple[np.ndarray, ...]
    truth: np.ndarray
    inv_scale: np.ndarray
    n_models: int

    @classmethod
    def build(cls, models: Sequence[TransitionModel], inv_scale: np.ndarray) -> _StackedMLPs:
        """Stack `models` (same obs_dim, action encoding and target_dims) with per-dim `inv_scale`."""
        depth = max(len(m.hidden) for m in models) + 1
        per_model = [_padded_layers(m, depth) for m in models]
        layers = []
        for k in range(depth):
            weights = [pm[k][0] for pm in per_model]
            w = np.concatenate(weights, axis=1) if k == 0 else _block_diagonal(weights)  # layer 0 reads all of v
            layers.append(_affine(w, np.concatenate([pm[k][1] for pm in per_model]), carry_one=k < depth - 1))
        first = models[0]
        n_t = len(first.target_dims)
        n_act = first.action_dim if first.n_discrete_actions is None else first.n_discrete_actions
        truth = np.zeros((layers[0].shape[0], len(models) * n_t))
        for i, m in enumerate(models):
            cols = np.arange(i * n_t, (i + 1) * n_t)
            truth[m.obs_dim + n_act + np.asarray(m.target_dims), cols] = 1.0
            if m.predict_delta:
                truth[np.asarray(m.target_dims), cols] = -1.0
        return cls(tuple(layers), truth, inv_scale, len(models))

    def errors(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Per-transition scaled squared errors (N, M) for rows ``v = [s, a, s', 1]``, and None when all are
        finite and at most :data:`MAX_ERROR`, else whether each model's outputs were all finite (M,)."""
        x = v
        for w in self.layers[:-1]:
            x = x @ w
            np.maximum(x, 0.0, out=x)
        with np.errstate(over="ignore", invalid="ignore"):
            net = x @ self.layers[-1]
            diff = net - v @ self.truth
            errors = (diff * diff).reshape(len(v), self.n_models, -1) @ self.inv_scale
        if errors.max() < MAX_ERROR:  # False for NaN too
            return errors, None
        return errors, np.isfinite(net).reshape(len(v), self.n_models, -1).all(axis=(0, 2))


def _affine(w: np.ndarray, b: np.ndarray, *, carry_one: bool) -> np.ndarray:
    """``[[w, 0], [b, 1]]`` (with `carry_one`) or ``[[w], [b]]``: ``x @ w + b`` on rows that end in a 1."""
    out = np.concatenate([w, b[None, :]])
    if not carry_one:
        return out
    one = np.zeros((len(out), 1))
    one[-1] = 1.0
    return np.concatenate([out, one], axis=1)


def _padded_layers(model: TransitionModel, depth: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """`model`'s layers as (W, b) with W's first rows on ``[s, a, s']``, its normalisation folded in, padded
    to `depth` layers."""
    params = [(lin.weight.detach().double().numpy().T, lin.bias.detach().double().numpy())
              for lin in model.net if isinstance(lin, torch.nn.Linear)]  # fmt: skip
    in_mean, in_std, out_mean, out_std = (
        getattr(model, name).detach().double().numpy() for name in ("in_mean", "in_std", "out_mean", "out_std")
    )
    w0, b0 = params[0]
    n_input = len(model.input_dims)
    n_act = w0.shape[0] - n_input
    first = np.zeros((2 * model.obs_dim + n_act, w0.shape[1]))
    first[np.asarray(model.input_dims)] = (w0 / in_std[:, None])[:n_input]
    first[model.obs_dim : model.obs_dim + n_act] = (w0 / in_std[:, None])[n_input:]
    params[0] = (first, b0 - (in_mean / in_std) @ w0)
    wl, bl = params[-1]
    params[-1] = (wl * out_std, bl * out_std + out_mean)
    if len(params) == depth:
        return params
    wl, bl = params[-1]
    n_out = len(bl)
    params[-1] = (np.concatenate([wl, -wl], axis=1), np.concatenate([bl, -bl]))
    params += [(np.eye(2 * n_out), np.zeros(2 * n_out))] * (depth - len(params) - 1)
    return [*params, (np.concatenate([np.eye(n_out), -np.eye(n_out)]), np.zeros(n_out))]


def _block_diagonal(blocks: Sequence[np.ndarray]) -> np.ndarray:
    """The block-diagonal matrix of 2-D `blocks`."""
    out = np.zeros((sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)))
    r = c = 0
    for b in blocks:
        out[r : r + b.shape[0], c : c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out


def change_variance(transitions: Transitions | tuple[np.ndarray, np.ndarray, np.ndarray],
                    target_dims: Sequence[int]) -> np.ndarray:  # fmt: skip
    """Per-dim variance of the observed change s' - s on `target_dims` (squared observation units; 1 where it is
    below 1e-12): the scale of :func:`carol.prediction_errors`' ``space="normalized"`` on these transitions, to
    pass as :class:`OnlineWeights`' ``scale``."""
    data = Transitions.coerce(transitions)
    obs = np.asarray(data.obs, dtype=np.float64).reshape(len(data), -1)
    nxt = np.asarray(data.next_obs, dtype=np.float64).reshape(obs.shape)
    dims = list(target_dims)
    var = (nxt[:, dims] - obs[:, dims]).var(axis=0)
    return np.where(var < 1e-12, 1.0, var)


def source_change_variance(models: Sequence[TransitionModel]) -> np.ndarray:
    """Per target dim, the mean over `models` of their output variance ``out_std ** 2``: the variance of the
    change s' - s on the sources' own data, an :class:`OnlineWeights` ``scale`` known before any target
    transition (ValueError unless every model predicts the change)."""
    if not models or not all(m.predict_delta for m in models):
        raise ValueError("source_change_variance needs transition models that predict the change s' - s")
    return np.mean([m.out_std.detach().double().numpy() ** 2 for m in models], axis=0)


class OnlineWeights:
    """Streaming context weights: ``w_i = softmax(-Ybar_i / temperature)`` over the sources not excluded.

    ``Ybar_i`` is source i's exponentially forgotten mean of the per-transition error
    ``e = sum_d (f_i(s, a)_d - s'_d)^2 / scale_d`` over the models' ``target_dims``: after transitions
    e_1..e_t, ``Ybar = sum_j a^(t-j) e_j / sum_j a^(t-j)`` with ``a = 0.5 ** (1 / half_life)``. It is the
    log-belief of a Bayesian update over "which source's dynamics hold now" with forgetting factor ``a``
    (old evidence is raised to the power ``a`` every step, as in dynamic model averaging), tempered by
    the effective count ``sum_j a^(t-j)`` so that ``temperature`` means what it means in carol's batch
    weights: with ``half_life=None`` (no forgetting) the weights after any transitions, one at a time or
    as one batch, equal ``carol.context_weights(models, those transitions, reduction="mean",
    temperature=temperature)`` in ``space="raw"`` (``scale=None``) or in ``space="normalized"`` (``scale``
    from :func:`change_variance` of the same transitions). Evidence older than ``half_life`` transitions
    counts half; after a switch of the dynamics the weights cross within
    ``ceil(half_life * log2(1 + gap_before / gap_after))`` transitions whatever came before, the gaps being
    the differences between the two sources' constant errors before and after.

    State is O(number of sources): the means, the effective count and the exclusion flags. A transition
    with NaN or inf is refused (ValueError, state unchanged). A model whose prediction is non-finite on a
    finite transition is excluded (weight 0) until :meth:`reset`, its error on that batch unused; when
    that would exclude every model, ValueError and state unchanged. Errors above :data:`MAX_ERROR`
    count as it.
    """

    def __init__(
        self,
        models: Sequence[TransitionModel],
        temperature: float = 0.1,
        *,
        half_life: float | None = None,
        scale: ArrayLike | None = None,
    ) -> None:
        self._check_models(models)
        if not (math.isfinite(temperature) and temperature > 0):
            raise ValueError(f"temperature must be a positive finite number, got {temperature}")
        if half_life is not None and not (math.isfinite(half_life) and half_life > 0):
            raise ValueError(f"half_life must be a positive finite number of transitions or None, got {half_life}")
        first = models[0]
        n_dims = len(first.target_dims)
        inv_scale = np.ones(n_dims) if scale is None else 1.0 / self._checked_scale(scale, n_dims)
        self.temperature = float(temperature)
        self.half_life = half_life
        self._decay = 1.0 if half_life is None else 0.5 ** (1.0 / half_life)
        self._net = _StackedMLPs.build(models, inv_scale)
        self._n_models = len(models)
        self._obs_dim, self._action_dim = first.obs_dim, first.action_dim
        self._n_discrete = first.n_discrete_actions
        self.reset()

    @staticmethod
    def _check_models(models: Sequence[TransitionModel]) -> None:
        """ValueError unless there are models and all take the same transitions and predict the same dims."""
        if not models:
            raise ValueError("OnlineWeights needs at least one transition model")
        shape = [(m.obs_dim, m.action_dim, m.n_discrete_actions, m.target_dims) for m in models]
        if any(s != shape[0] for s in shape):
            raise ValueError("all transition models must take the same obs and action sizes and predict the same "
                             "target_dims to be comparable")  # fmt: skip

    @staticmethod
    def _checked_scale(scale: ArrayLike, n_dims: int) -> np.ndarray:
        """`scale` as a float64 vector of `n_dims` positive finite numbers (ValueError otherwise)."""
        s = np.asarray(scale, dtype=np.float64).reshape(-1)
        if s.shape != (n_dims,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise ValueError(f"scale must be {n_dims} positive finite numbers (one per target dim), got {s}")
        return s

    def reset(self) -> None:
        """Forget all evidence and readmit excluded models: uniform weights again."""
        n = self._n_models
        self._mean = np.zeros(n)
        self._count = 0.0
        self._excluded = np.zeros(n, dtype=bool)
        self._any_excluded = False
        self._weights = np.full(n, 1.0 / n)

    @property
    def weights(self) -> np.ndarray:
        """The current weights in source order (a copy), summing to 1."""
        return self._weights.copy()

    @property
    def mean_errors(self) -> np.ndarray:
        """Each source's forgotten mean error ``Ybar`` (0 before any transition; meaningless where excluded)."""
        return self._mean.copy()

    @property
    def excluded(self) -> np.ndarray:
        """Which sources are excluded (a non-finite prediction since the last reset)."""
        return self._excluded.copy()

    @property
    def effective_count(self) -> float:
        """The number of transitions the evidence amounts to, ``sum_j a^(t-j)`` (at most ``1 / (1 - a)``)."""
        return self._count

    def update(self, obs: ArrayLike, action: ArrayLike, next_obs: ArrayLike) -> np.ndarray:
        """Take one transition (obs of shape (obs_dim,)) or a batch in order ((N, obs_dim), actions (N, ...));
        return the weights after it."""
        errors, finite = self._net.errors(self._encoded(obs, action, next_obs))
        return self._absorb(errors, finite)

    def observe_errors(self, errors: ArrayLike) -> np.ndarray:
        """Take per-transition errors, (n_sources,) for one transition or (N, n_sources) in order, and return
        the weights. A NaN marks that source's prediction as non-finite (the source is excluded); +inf counts
        as :data:`MAX_ERROR`."""
        e = np.asarray(errors, dtype=np.float64)
        e = e.reshape(1, -1) if e.ndim == 1 else e
        if e.ndim != 2 or e.shape[1] != self._n_models or len(e) == 0:
            raise ValueError(f"errors must be (n_sources,) or (N, n_sources) with n_sources={self._n_models}, "
                             f"got shape {np.shape(errors)}")  # fmt: skip
        if np.any(e < 0):
            raise ValueError(f"errors must be non-negative, got {np.nanmin(e)}")
        return self._absorb(e, np.asarray(~np.isnan(e).any(axis=0), dtype=bool))

    def _absorb(self, errors: np.ndarray, finite: np.ndarray | None) -> np.ndarray:
        """Fold non-negative `errors` (N, n_sources) into the forgotten means and return the new weights.
        `finite` None: all errors are finite and at most MAX_ERROR; else the sources whose predictions were
        all finite (the others are excluded, their errors unused; larger errors count as MAX_ERROR)."""
        excluded = self._excluded
        if finite is not None:
            excluded = excluded | ~finite
            if excluded.all():
                raise ValueError("every source's transition model gave a non-finite prediction; no weights remain")
            errors = np.where(finite, np.minimum(errors, MAX_ERROR), 0.0)
        n = len(errors)
        keep = self._decay**n * self._count
        if n == 1:
            fresh, batch = 1.0, errors[0]
        else:
            ages = self._decay ** np.arange(n - 1, -1, -1, dtype=np.float64)
            fresh = float(ages.sum())
            batch = (ages / fresh) @ errors  # a convex combination: finite
        count = keep + fresh
        self._mean = (keep / count) * self._mean + (fresh / count) * batch
        self._count, self._excluded = count, excluded
        self._any_excluded = self._any_excluded or finite is not None and bool(excluded.any())
        self._weights = self._softmax()
        return self._weights.copy()

    def _softmax(self) -> np.ndarray:
        """``softmax(-Ybar / temperature)`` over the sources not excluded (0 for the excluded), max-shifted."""
        if not self._any_excluded:
            shifted = self._mean - min(self._mean.tolist())
        else:
            best = min(self._mean[~self._excluded].tolist())
            shifted = np.where(self._excluded, np.inf, self._mean - best)
        with np.errstate(over="ignore"):  # a shift beyond float range: exp(-inf) = 0, as it should be
            z = np.exp(shifted * (-1.0 / self.temperature))
        return z / z.sum()

    def _encoded(self, obs: ArrayLike, action: ArrayLike, next_obs: ArrayLike) -> np.ndarray:
        """The rows ``[s, a, s', 1]`` (N, 2 obs_dim + action width + 1; a one-hot for discrete actions); ValueError
        for a bad shape or a NaN or inf anywhere."""
        o = np.asarray(obs, dtype=np.float64)
        o = o.reshape(1 if o.size == self._obs_dim else len(o), -1)
        nxt = np.asarray(next_obs, dtype=np.float64)
        a = np.asarray(action, dtype=np.float64)
        width = 1 if self._n_discrete is not None else self._action_dim
        if o.shape[1] != self._obs_dim or nxt.size != o.size or a.size != len(o) * width:
            shapes = f"{np.shape(obs)}, {np.shape(action)}, {np.shape(next_obs)}"
            raise ValueError(f"a transition needs {self._obs_dim} obs and next_obs values and {width} action "
                             f"value(s), got shapes {shapes}")  # fmt: skip
        v = np.concatenate([o, a.reshape(len(o), width), nxt.reshape(o.shape), np.ones((len(o), 1))], axis=1)
        if not np.isfinite(v).all():
            raise ValueError("the transition holds NaN or inf; it is refused and the weights are unchanged")
        return v if self._n_discrete is None else self._one_hot(v)

    def _one_hot(self, v: np.ndarray) -> np.ndarray:
        """Rows ``[s, a, s', 1]`` with the discrete action column replaced by its one-hot code."""
        n, k = self._obs_dim, self._n_discrete
        assert k is not None
        index = v[:, n].astype(np.int64)
        if np.any(index != v[:, n]) or np.any(index < 0) or np.any(index >= k):
            raise ValueError(f"discrete actions must be integers in [0, {k}), got {v[:, n]}")
        return np.concatenate([v[:, :n], np.eye(k)[index], v[:, n + 1 :]], axis=1)


class MixturePolicy:
    """Algorithm 1's mixture of the sources under the current weights of an :class:`OnlineWeights`, as a
    deterministic policy (``predict(obs) -> action``, also callable), one observation at a time.

    Eq. 5 pulls the target towards ``sum_i w_i D(pi_i, pi_g)``; acting with its pointwise minimiser needs no
    training: for continuous actions the weighted mean of the sources' deterministic actions (the minimiser
    of eq. 5's weighted squared distance, and the mean of the KL minimiser for Gaussian sources; within the
    action bounds, a convex combination of actions that are); for discrete actions the argmax of the
    weighted sum of the sources' action probabilities (the KL(pi_i || pi_g) minimiser is that mixture) or,
    for DQN sources, of their Q-values (eqs. 7-8 weigh Q-values so). Sources of weight 0 are not queried.
    """

    def __init__(self, sources: Sequence[Source], online: OnlineWeights) -> None:
        if len(sources) != len(online.weights):
            raise ValueError(f"{len(sources)} sources but {len(online.weights)} online weights")
        spaces = {(repr(s.observation_space), repr(s.action_space)) for s in sources}
        if len(spaces) != 1:
            raise ValueError("all sources must share one observation and one action space")
        self.sources = list(sources)
        self.online = online
        self.discrete = isinstance(sources[0].action_space, gym.spaces.Discrete)
        self._acts = [deterministic_action(s.model) for s in self.sources]

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The mixture's action for one observation under the current weights."""
        weights = self.online.weights.tolist()
        if not self.discrete:
            return np.asarray(sum(w * act(obs) for act, w in zip(self._acts, weights, strict=True) if w > 0))
        active = [(s, w) for s, w in zip(self.sources, weights, strict=True) if w > 0]
        scores = sum(w * _action_scores(s, obs) for s, w in active)
        return np.asarray(int(np.argmax(scores)))

    __call__ = predict


def _action_scores(source: Source, obs: np.ndarray) -> np.ndarray:
    """Per-action scores of a discrete source for one observation: probabilities (actor-critic) or Q-values
    (DQN)."""
    policy = source.model.policy
    obs_t = policy.obs_to_tensor(obs)[0]
    with torch.no_grad():
        if isinstance(source.model, DQN):
            return source.model.q_net(obs_t).reshape(-1).cpu().numpy()
        dist = policy.get_distribution(obs_t).distribution if isinstance(policy, ActorCriticPolicy) else None
    if not isinstance(dist, torch.distributions.Categorical):
        raise TypeError(f"source {source.name!r}: discrete mixtures need categorical actor-critic or DQN sources")
    return dist.probs.reshape(-1).cpu().numpy()


class OnlineWeightsWrapper(gym.Wrapper[Any, Any, Any, Any]):
    """Feeds every transition of `env` (the observation, the action passed to ``step``, the next observation)
    to `online` and reports the weights after it in ``info[INFO_KEY]`` (after ``reset`` too). With
    `reset_each_episode` (default) the weights start uniform at every ``reset``, so episodes are independent."""

    def __init__(self, env: gym.Env[Any, Any], online: OnlineWeights, *, reset_each_episode: bool = True) -> None:
        super().__init__(env)
        self.online = online
        self.reset_each_episode = reset_each_episode
        self._obs: Any = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        if self.reset_each_episode:
            self.online.reset()
        self._obs = obs
        return obs, {**info, INFO_KEY: self.online.weights}

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        weights = self.online.update(self._obs, action, next_obs)
        self._obs = next_obs
        return next_obs, reward, terminated, truncated, {**info, INFO_KEY: weights}
