"""Source knowledge: an SB3 model plus its transition model; loading, saving and compatibility checks."""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm

from carol._io import atomic_write
from carol.transition import TransitionModel

__all__ = [
    "ALGORITHMS",
    "Source",
    "SourceLoadError",
    "SpaceMismatchError",
    "check_sources",
    "load_source",
    "save_source",
    "validate_weights",
]

#: SB3 algorithms a source may come from, by name.
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"PPO": PPO, "DQN": DQN, "TD3": TD3, "SAC": SAC}

MODEL_FILE, TRANSITION_FILE, META_FILE = "model.zip", "transition.pt", "source.json"


class SpaceMismatchError(ValueError):
    """A source's observation or action space differs from the target's."""


class SourceLoadError(ValueError):
    """A source file exists but cannot be loaded."""


@dataclass(frozen=True)
class Source:
    """One source task's knowledge: an SB3 model and (optionally) its transition model (context)."""

    name: str
    model: BaseAlgorithm
    transition_model: TransitionModel | None = None

    @property
    def observation_space(self) -> gym.Space:
        return self.model.observation_space

    @property
    def action_space(self) -> gym.Space:
        return self.model.action_space


def save_source(source: Source, directory: str | os.PathLike[str]) -> Path:
    """Write ``model.zip``, ``transition.pt`` (if any) and ``source.json`` into ``directory``, atomically."""
    directory = Path(directory)
    atomic_write(directory / MODEL_FILE, source.model.save)
    if source.transition_model is not None:
        source.transition_model.save(directory / TRANSITION_FILE)
    meta = {"name": source.name, "algorithm": _algorithm_name(source.model)}
    atomic_write(directory / META_FILE, lambda f: f.write(json.dumps(meta, indent=2).encode()))
    return directory


def load_source(
    path: str | os.PathLike[str] | tuple[str | os.PathLike[str], str | os.PathLike[str] | None],
    *,
    name: str | None = None,
    algorithm: str | None = None,
    device: str = "cpu",
) -> Source:
    """Load a source from a directory written by :func:`save_source`, or from ``(model_zip, transition_pt)``.

    The algorithm is read from ``source.json``, else from the zip's policy class, unless given.
    Missing files raise FileNotFoundError, unreadable ones :class:`SourceLoadError`; both name the file.
    """
    meta: dict[str, str] = {}
    if isinstance(path, tuple):
        model_path, transition_path = Path(path[0]), None if path[1] is None else Path(path[1])
    else:
        directory = Path(path)
        if not directory.is_dir():
            raise FileNotFoundError(f"source directory not found: {directory}")
        model_path, transition_path = directory / MODEL_FILE, directory / TRANSITION_FILE
        if (directory / META_FILE).is_file():
            meta = json.loads((directory / META_FILE).read_text())
        if not transition_path.is_file():
            transition_path = None
    if not model_path.is_file():
        raise FileNotFoundError(f"source model file not found: {model_path}")
    algo_name = algorithm or meta.get("algorithm") or _detect_algorithm(model_path)
    if algo_name not in ALGORITHMS:
        raise SourceLoadError(
            f"unknown algorithm {algo_name!r} for {model_path}; expected one of {list(ALGORITHMS)}"
        )
    try:
        model = ALGORITHMS[algo_name].load(model_path, device=device)
    except Exception as err:
        raise SourceLoadError(f"cannot load {algo_name} model from {model_path}: {err}") from err
    transition = None if transition_path is None else TransitionModel.load(transition_path)
    return Source(name or meta.get("name") or model_path.parent.name or model_path.stem, model, transition)


def check_sources(sources: Sequence[Source], observation_space: gym.Space, action_space: gym.Space) -> None:
    """Raise :class:`SpaceMismatchError` naming the first source whose spaces differ from the target's."""
    for src in sources:
        for kind, theirs, ours in (
            ("observation", src.observation_space, observation_space),
            ("action", src.action_space, action_space),
        ):
            if theirs != ours:
                raise SpaceMismatchError(
                    f"source {src.name!r} has {kind} space {theirs}, but the target has {ours}"
                )


def validate_weights(weights: Sequence[float] | np.ndarray, n_sources: int) -> torch.Tensor:
    """Check ``n_sources`` finite, non-negative weights summing to 1; return them as a float32 tensor."""
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.shape != (n_sources,):
        raise ValueError(f"expected {n_sources} weights (one per source), got {w.shape[0]}")
    if n_sources and (not np.all(np.isfinite(w)) or np.any(w < 0) or not np.isclose(w.sum(), 1.0, atol=1e-6)):
        raise ValueError(f"weights must be finite, non-negative and sum to 1, got {w}")
    return torch.as_tensor(w, dtype=torch.float32)


def _algorithm_name(model: BaseAlgorithm) -> str:
    for algo_name, cls in ALGORITHMS.items():
        if isinstance(model, cls):
            return algo_name
    raise TypeError(
        f"unsupported source model type {type(model).__name__}; expected one of {list(ALGORITHMS)}"
    )


def _detect_algorithm(model_path: Path) -> str:
    """Infer the algorithm from the policy class module recorded in an SB3 zip."""
    try:
        with zipfile.ZipFile(model_path) as archive:
            data = json.loads(archive.read("data"))
        module = data["policy_class"]["__module__"]
    except Exception as err:
        raise SourceLoadError(f"{model_path} is not a readable SB3 model zip: {err}") from err
    for algo_name in ALGORITHMS:
        if f".{algo_name.lower()}." in f"{module}.":
            return algo_name
    if module == "stable_baselines3.common.policies":  # ActorCriticPolicy: PPO's policy class
        return "PPO"
    raise SourceLoadError(
        f"cannot tell the algorithm of {model_path} from policy module {module!r}; pass algorithm="
    )
