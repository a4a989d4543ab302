"""Context representation (paper eqs. 1-2): MLP transition model f(s, a) -> s' fitted by gradient descent."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from runkit.atomic import atomic_write

__all__ = [
    "PAPER_TRANSITION_HIDDEN",
    "TransitionFitReport",
    "TransitionModel",
    "TransitionModelLoadError",
    "fit_transition_model",
    "load_transition_model",
]

#: Hidden widths of the paper's 4-layer transition MLP {16, 32, 16, out} (CarRacing, LunarLander).
PAPER_TRANSITION_HIDDEN: tuple[int, ...] = (16, 32, 16)

_FORMAT = "carol.transition/1"


class TransitionModelLoadError(ValueError):
    """A transition-model file exists but cannot be read as one."""


class TransitionModel(nn.Module):
    """MLP ``f(s, a) -> s'[target_dims]`` with input/output normalisation stored as buffers.

    ``input_dims``/``target_dims`` select the observation dimensions fed in and predicted (None: all).
    With ``predict_delta`` the network regresses ``s'[target_dims] - s[target_dims]``; predictions are
    always returned as next states in raw units. Discrete actions (``n_discrete_actions``) are one-hot.
    """

    # The normalisation buffers (raw units): network input mean and std, regression target mean and std.
    in_mean: torch.Tensor
    in_std: torch.Tensor
    out_mean: torch.Tensor
    out_std: torch.Tensor

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        *,
        hidden: Sequence[int] = PAPER_TRANSITION_HIDDEN,
        input_dims: Sequence[int] | None = None,
        target_dims: Sequence[int] | None = None,
        predict_delta: bool = True,
        n_discrete_actions: int | None = None,
    ) -> None:
        super().__init__()
        self.obs_dim = int(obs_dim)
        self.action_dim = int(action_dim)
        self.hidden = tuple(int(h) for h in hidden)
        self.input_dims = _dims(input_dims, self.obs_dim, "input_dims")
        self.target_dims = _dims(target_dims, self.obs_dim, "target_dims")
        self.predict_delta = bool(predict_delta)
        self.n_discrete_actions = None if n_discrete_actions is None else int(n_discrete_actions)
        act_width = self.n_discrete_actions if self.n_discrete_actions is not None else self.action_dim
        n_in, n_out = len(self.input_dims) + act_width, len(self.target_dims)
        layers: list[nn.Module] = []
        for width in self.hidden:
            layers += [nn.Linear(n_in, width), nn.ReLU()]
            n_in = width
        layers.append(nn.Linear(n_in, n_out))
        self.net = nn.Sequential(*layers)
        self.register_buffer("in_mean", torch.zeros(len(self.input_dims) + act_width))
        self.register_buffer("in_std", torch.ones(len(self.input_dims) + act_width))
        self.register_buffer("out_mean", torch.zeros(n_out))
        self.register_buffer("out_std", torch.ones(n_out))

    @property
    def metadata(self) -> dict[str, Any]:
        """Constructor arguments (JSON-serialisable); ``TransitionModel(**metadata)`` rebuilds the shell."""
        return {
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "hidden": list(self.hidden),
            "input_dims": list(self.input_dims),
            "target_dims": list(self.target_dims),
            "predict_delta": self.predict_delta,
            "n_discrete_actions": self.n_discrete_actions,
        }

    def encode_inputs(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Raw (unnormalised) network input: selected state dims and the (one-hot) action."""
        obs = obs.reshape(len(obs), -1).float()
        if self.n_discrete_actions is not None:
            acts = nn.functional.one_hot(actions.reshape(-1).long(), self.n_discrete_actions).float()
        else:
            acts = actions.reshape(len(actions), -1).float()
        return torch.cat([obs[:, list(self.input_dims)], acts], dim=1)

    def raw_target(self, obs: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """What the network regresses, in raw units: ``s'`` or ``s' - s`` on ``target_dims``."""
        idx = list(self.target_dims)
        nxt = next_obs.reshape(len(next_obs), -1).float()[:, idx]
        return nxt - obs.reshape(len(obs), -1).float()[:, idx] if self.predict_delta else nxt

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Predicted next state on ``target_dims``, raw units."""
        x = (self.encode_inputs(obs, actions) - self.in_mean) / self.in_std
        y = self.net(x) * self.out_std + self.out_mean
        if self.predict_delta:
            y = y + obs.reshape(len(obs), -1).float()[:, list(self.target_dims)]
        return y

    @torch.no_grad()
    def predict(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Numpy convenience for :meth:`forward`."""
        return self(torch.as_tensor(np.asarray(obs)), torch.as_tensor(np.asarray(actions))).numpy()

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write one small file (state dict + JSON metadata), atomically."""
        payload = {"format": _FORMAT, "metadata": json.dumps(self.metadata), "state_dict": self.state_dict()}
        return atomic_write(path, lambda f: torch.save(payload, f))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TransitionModel:
        """Read a file written by :meth:`save`; errors name the file."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"transition model file not found: {path}")
        try:
            payload = torch.load(path, map_location="cpu", weights_only=True)
            if not isinstance(payload, dict) or payload.get("format") != _FORMAT:
                raise ValueError(f"not a {_FORMAT} file")
            model = cls(**json.loads(payload["metadata"]))
            model.load_state_dict(payload["state_dict"])
        except Exception as err:
            raise TransitionModelLoadError(f"cannot load transition model from {path}: {err}") from err
        return model.eval()


def load_transition_model(path: str | os.PathLike[str]) -> TransitionModel:
    """Load a :class:`TransitionModel` saved with :meth:`TransitionModel.save`."""
    return TransitionModel.load(path)


@dataclass(frozen=True)
class TransitionFitReport:
    """Outcome of :func:`fit_transition_model`.

    ``val_mse`` is the held-out error in raw units (the observation's units squared: mean over samples of the
    squared error summed over predicted dims, the per-sample term of eq. 3 with ``space="raw"``);
    ``val_nochange_mse`` is the same for predicting s' = s. ``val_error_normalized`` is the held-out error on
    the scale of :func:`carol.prediction_errors` (``reduction="mean"``, ``space="normalized"``: each dim
    divided by the variance of the observed change s' - s on the held-out rows; dimensionless, 1.0 per
    predicted dim = as bad as predicting the average change), so it reads against a target's eq. 3 errors.
    Validation fields are None when ``val_fraction == 0``. ``train_loss`` is in the network's standardised
    regression units.
    """

    n_train: int
    n_val: int
    train_loss: float
    val_mse: float | None
    val_mse_per_dim: list[float] | None
    val_nochange_mse: float | None
    loss_history: list[float] = field(repr=False)
    val_error_normalized: float | None = None


def fit_transition_model(
    obs: np.ndarray,
    actions: np.ndarray,
    next_obs: np.ndarray,
    *,
    hidden: Sequence[int] = PAPER_TRANSITION_HIDDEN,
    epochs: int = 100,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    seed: int = 0,
    val_fraction: float = 0.2,
    predict_delta: bool = True,
    input_dims: Sequence[int] | None = None,
    target_dims: Sequence[int] | None = None,
    n_discrete_actions: int | None = None,
) -> tuple[TransitionModel, TransitionFitReport]:
    """Fit ``f(s, a) -> s'`` by Adam on the squared error of eq. 2 (in normalised target units).

    ``actions`` is (N, act_dim) for continuous actions, or (N,) integers with ``n_discrete_actions`` set.
    A random ``val_fraction`` of the samples is held out and reported on. Deterministic for a fixed seed.
    """
    if not 0.0 <= val_fraction < 1.0:
        raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
    obs_t, act_t, next_t = _fit_tensors(obs, actions, next_obs, n_discrete_actions)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(obs_t))
    n_val = int(round(val_fraction * len(order)))
    val_idx, train_idx = torch.as_tensor(order[:n_val]), torch.as_tensor(order[n_val:])
    if len(train_idx) == 0:
        raise ValueError("no training samples left after the validation split")

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = TransitionModel(
            obs_t.shape[1],
            1 if n_discrete_actions is not None else act_t.shape[1],
            hidden=hidden,
            input_dims=input_dims,
            target_dims=target_dims,
            predict_delta=predict_delta,
            n_discrete_actions=n_discrete_actions,
        )
    x_n, y_n = _normalise(model, model.encode_inputs(obs_t, act_t), model.raw_target(obs_t, next_t), train_idx)
    history = _train(model, x_n, y_n, train_idx, epochs, batch_size, learning_rate, seed)

    val: dict[str, Any] = {}
    if n_val > 0:
        val = _validation(model, obs_t[val_idx], act_t[val_idx], next_t[val_idx])
    return model, TransitionFitReport(
        n_train=len(train_idx),
        n_val=n_val,
        train_loss=history[-1] if history else float("nan"),
        val_mse=val.get("val_mse"),
        val_mse_per_dim=val.get("val_mse_per_dim"),
        val_nochange_mse=val.get("val_nochange_mse"),
        loss_history=history,
        val_error_normalized=val.get("val_error_normalized"),
    )


@torch.no_grad()
def _validation(model: TransitionModel, obs: torch.Tensor, act: torch.Tensor, nxt: torch.Tensor) -> dict[str, Any]:
    """The validation fields of :class:`TransitionFitReport` on held-out rows (raw and normalised)."""
    dims = list(model.target_dims)
    sq = (model(obs, act) - nxt[:, dims]) ** 2
    change = (nxt - obs)[:, dims]
    var = change.var(0, unbiased=False)
    scale = torch.where(var < 1e-12, torch.ones_like(var), var)
    return {"val_mse": sq.sum(1).mean().item(), "val_mse_per_dim": sq.mean(0).tolist(),
            "val_nochange_mse": (change**2).sum(1).mean().item(),
            "val_error_normalized": (sq / scale).sum(1).mean().item()}  # fmt: skip


def _fit_tensors(
    obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray, n_discrete_actions: int | None
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(obs, actions, next_obs) as tensors: float32 rows, integer actions when discrete; equal lengths."""
    obs_t = torch.as_tensor(np.asarray(obs, dtype=np.float32))
    obs_t = obs_t.reshape(len(obs_t), -1)
    next_t = torch.as_tensor(np.asarray(next_obs, dtype=np.float32)).reshape(obs_t.shape)
    act_np = np.asarray(actions)
    act_t = torch.as_tensor(act_np if n_discrete_actions is not None else act_np.astype(np.float32))
    if n_discrete_actions is None:
        act_t = act_t.reshape(len(act_t), -1)
    if not len(obs_t) == len(act_t) == len(next_t):
        raise ValueError(f"length mismatch: obs {len(obs_t)}, actions {len(act_t)}, next_obs {len(next_t)}")
    return obs_t, act_t, next_t


def _normalise(
    model: TransitionModel, x: torch.Tensor, y: torch.Tensor, train_idx: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Set ``model``'s normalisation buffers from the training rows; return the normalised inputs and targets."""
    model.in_mean.copy_(x[train_idx].mean(0))
    model.in_std.copy_(_safe_std(x[train_idx]))
    model.out_mean.copy_(y[train_idx].mean(0))
    model.out_std.copy_(_safe_std(y[train_idx]))
    return (x - model.in_mean) / model.in_std, (y - model.out_mean) / model.out_std


def _train(
    model: TransitionModel,
    x_n: torch.Tensor,
    y_n: torch.Tensor,
    train_idx: torch.Tensor,
    epochs: int,
    batch_size: int,
    learning_rate: float,
    seed: int,
) -> list[float]:
    """Adam on the normalised squared error over shuffled minibatches; the mean training loss per epoch."""
    optimizer = torch.optim.Adam(model.net.parameters(), lr=learning_rate)
    generator = torch.Generator().manual_seed(seed)
    history: list[float] = []
    model.train()
    for _ in range(epochs):
        perm = train_idx[torch.randperm(len(train_idx), generator=generator)]
        total = 0.0
        for start in range(0, len(perm), batch_size):
            batch = perm[start : start + batch_size]
            loss = ((model.net(x_n[batch]) - y_n[batch]) ** 2).sum(1).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += loss.item() * len(batch)
        history.append(total / len(perm))
    model.eval()
    return history


def _dims(dims: Sequence[int] | None, obs_dim: int, name: str) -> tuple[int, ...]:
    out = tuple(range(obs_dim)) if dims is None else tuple(int(d) for d in dims)
    if not out or any(not 0 <= d < obs_dim for d in out) or len(set(out)) != len(out):
        raise ValueError(f"{name} must be distinct indices in [0, {obs_dim}), got {dims}")
    return out


def _safe_std(x: torch.Tensor) -> torch.Tensor:
    std = x.std(0, unbiased=False)
    return torch.where(std < 1e-8, torch.ones_like(std), std)
