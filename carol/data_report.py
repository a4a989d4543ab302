"""Is the context data good enough? Its size and how much of it lies outside each source model's training data;
the weights JSON that ``python -m carol weights`` writes, and reading it back (:func:`read_weights_report`,
:func:`read_weights`).

Outside the training distribution: a transition whose state inputs (the model's ``input_dims`` of s) put any
dimension more than :data:`OUTSIDE_Z` training standard deviations from the training mean (the mean and std
every :class:`carol.TransitionModel` stores to normalise its inputs). By Chebyshev's inequality at most
1/OUTSIDE_Z^2 = 6.25% of any training distribution lies that far out on one dimension (a Gaussian: 0.006%),
so a larger share on target data means the model is asked about states it never saw. Above
:data:`EXTRAPOLATION_SHARE` for some model the report warns that the weights extrapolate.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from carol.data import Transitions
from carol.transition import TransitionModel

__all__ = [
    "EXTRAPOLATION_SHARE",
    "OUTSIDE_Z",
    "DataReport",
    "WeightsReport",
    "data_report",
    "outside_share",
    "read_weights",
    "read_weights_report",
]

OUTSIDE_Z = 4.0
"""Distance from a model's training mean, in training standard deviations, beyond which an input dimension
counts as outside its training distribution."""

EXTRAPOLATION_SHARE = 0.05
"""Share of transitions outside a model's training distribution above which the weights extrapolate."""


@dataclass(frozen=True)
class DataReport:
    """Size of the context data and each source model's share of transitions outside its training inputs."""

    transitions: int
    episodes: int
    outside: dict[str, float]
    """Source name -> share of transitions outside that model's training distribution, in [0, 1]."""

    def warnings(self) -> list[str]:
        """One line per model whose share exceeds EXTRAPOLATION_SHARE (empty: the data look in range)."""
        return [
            f"{share:.1%} of the transitions lie outside the training inputs of {name!r} (more than "
            f"{EXTRAPOLATION_SHARE:.0%}): its error, and so the weights, extrapolate"
            for name, share in self.outside.items()
            if share > EXTRAPOLATION_SHARE
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: transitions, episodes, outside, outside_z, extrapolation_share, warnings."""
        return {"transitions": self.transitions, "episodes": self.episodes, "outside": dict(self.outside),
                "outside_z": OUTSIDE_Z, "extrapolation_share": EXTRAPOLATION_SHARE,
                "warnings": self.warnings()}  # fmt: skip


def outside_share(model: TransitionModel, transitions: Transitions) -> float:
    """Share of ``transitions`` whose state inputs lie outside ``model``'s training distribution (see module)."""
    obs = torch.as_tensor(np.asarray(transitions.obs, dtype=np.float32)).reshape(len(transitions), -1)
    n_state = len(model.input_dims)
    mean, std = torch.as_tensor(model.in_mean)[:n_state], torch.as_tensor(model.in_std)[:n_state]
    with torch.no_grad():
        z = (obs[:, list(model.input_dims)] - mean) / std
    return float((z.abs() > OUTSIDE_Z).any(dim=1).double().mean())


def data_report(names: Sequence[str], models: Sequence[TransitionModel], transitions: Transitions) -> DataReport:
    """The :class:`DataReport` of ``transitions`` for the source models (``names[i]`` names ``models[i]``)."""
    if len(names) != len(models):
        raise ValueError(f"{len(names)} names for {len(models)} models")
    lengths = transitions.episode_lengths
    outside = {name: outside_share(model, transitions) for name, model in zip(names, models, strict=True)}
    return DataReport(len(transitions), 1 if lengths is None else len(lengths), outside)


@dataclass(frozen=True)
class WeightsReport:
    """The weights of the sources on one context dataset, with their interval and the data report."""

    sources: list[str]
    errors: list[float]
    """Eq. 3 per source."""
    weights: list[float]
    """Eq. 4 per source, summing to 1."""
    interval: list[list[float]]
    """Bootstrap interval over episodes of each weight, (n_sources, 2)."""
    level: float
    temperature: float
    reduction: str
    dataset: str
    data: DataReport

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (the file ``python -m carol weights --json`` writes)."""
        return {"sources": self.sources, "errors": self.errors, "weights": self.weights, "interval": self.interval,
                "level": self.level, "temperature": self.temperature, "reduction": self.reduction,
                "dataset": self.dataset, "data": self.data.to_dict()}  # fmt: skip


def read_weights_report(path: str | os.PathLike[str], sources: Sequence[str]) -> WeightsReport:
    """The :class:`WeightsReport` of a ``python -m carol weights --json`` file, its per-source fields in the
    order of ``sources`` (names).

    ValueError naming the file when it is unreadable, names other sources, or its weights are not finite,
    non-negative and summing to 1."""
    path = Path(path)
    try:
        raw = json.loads(path.read_text())
        names = [str(name) for name in raw["sources"]]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{path}: not a weights file of `python -m carol weights` ({err})") from err
    if sorted(names) != sorted(sources) or len(set(names)) != len(names):
        raise ValueError(f"{path}: weights for sources {names}, but the sources are {list(sources)}")
    try:
        report = _report_in_order(raw, [names.index(name) for name in sources])
    except (KeyError, IndexError, TypeError, ValueError) as err:
        raise ValueError(f"{path}: not a weights file of `python -m carol weights` ({err!r})") from err
    w = np.asarray(report.weights)
    if not np.all(np.isfinite(w)) or np.any(w < 0) or not np.isclose(w.sum(), 1.0, atol=1e-6):
        raise ValueError(f"{path}: weights must be finite, non-negative and sum to 1, got {w.tolist()}")
    return report


def _report_in_order(raw: dict[str, Any], order: list[int]) -> WeightsReport:
    """The WeightsReport of a parsed weights JSON, its per-source lists taken in `order` (index per source)."""
    names = [str(raw["sources"][k]) for k in order]
    errors, weights = ([float(raw[key][k]) for k in order] for key in ("errors", "weights"))
    interval = [[float(raw["interval"][k][0]), float(raw["interval"][k][1])] for k in order]
    data = raw["data"]
    report = DataReport(int(data["transitions"]), int(data["episodes"]),
                        {name: float(data["outside"][name]) for name in names})  # fmt: skip
    return WeightsReport(names, errors, weights, interval, float(raw["level"]), float(raw["temperature"]),
                         str(raw["reduction"]), str(raw["dataset"]), report)  # fmt: skip


def read_weights(path: str | os.PathLike[str], sources: Sequence[str]) -> np.ndarray:
    """The weights of :func:`read_weights_report` (same file, same errors), in the order of ``sources``, float64."""
    return np.asarray(read_weights_report(path, sources).weights, dtype=np.float64)
