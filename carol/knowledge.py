"""Source knowledge: an SB3 model plus its transition model; loading, saving and compatibility checks."""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor

from carol.transition import TransitionModel
from runkit.atomic import atomic_write

__all__ = [
    "ALGORITHMS",
    "Source",
    "SourceLoadError",
    "SourceWeights",
    "SpaceMismatchError",
    "check_sources",
    "check_transition_model",
    "deterministic_action",
    "load_source",
    "save_source",
    "validate_weights",
]

#: SB3 algorithms a source may come from, by name.
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"PPO": PPO, "DQN": DQN, "TD3": TD3, "SAC": SAC}

MODEL_FILE, TRANSITION_FILE, META_FILE = "model.zip", "transition.pt", "source.json"

#: One weight per source: finite, non-negative, summing to 1 (:func:`validate_weights`).
SourceWeights = Sequence[float] | np.ndarray


class SpaceMismatchError(ValueError):
    """A source's policy or transition model does not fit the target's observation or action space."""


class SourceLoadError(ValueError):
    """A source file exists but cannot be loaded."""


@dataclass(frozen=True)
class Source:
    """One source task's knowledge: an SB3 model and (optionally) its transition model (context).

    ``model_file`` and ``transition_file`` are where :func:`load_source` read them (None when built in
    memory); error messages name them.
    """

    name: str
    model: BaseAlgorithm
    transition_model: TransitionModel | None = None
    model_file: Path | None = field(default=None, compare=False, repr=False)
    transition_file: Path | None = field(default=None, compare=False, repr=False)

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
            meta = _read_meta(directory / META_FILE)
        if not transition_path.is_file():
            transition_path = None
    if not model_path.is_file():
        raise FileNotFoundError(f"source model file not found: {model_path}")
    algo_name = algorithm or meta.get("algorithm") or _detect_algorithm(model_path)
    if algo_name not in ALGORITHMS:
        raise SourceLoadError(f"unknown algorithm {algo_name!r} for {model_path}; expected one of {list(ALGORITHMS)}")
    try:
        model = ALGORITHMS[algo_name].load(model_path, device=device)
    except Exception as err:
        raise SourceLoadError(f"cannot load {algo_name} model from {model_path}: {err}") from err
    transition = None if transition_path is None else TransitionModel.load(transition_path)
    return Source(
        name or meta.get("name") or model_path.parent.name or model_path.stem,
        model,
        transition,
        model_file=model_path,
        transition_file=transition_path,
    )


def deterministic_action(model: Any) -> Callable[[np.ndarray], np.ndarray]:
    """obs -> ``model.predict(obs, deterministic=True)[0]`` for one unbatched observation, the same numbers.

    For SB3's own actor-critic MLP policy (PPO's ``MlpPolicy``) with non-image Box spaces and Gaussian actions
    it runs the actor's layers alone: no eval-mode switch, checks or distribution per call, about 3x faster
    than ``predict``. Anything else (other models, anything with SB3's ``predict``, a policy replaced since,
    batched or non-finite observations) goes through ``predict``."""
    policy = getattr(model, "policy", None)
    if not (
        type(policy) is ActorCriticPolicy
        and isinstance(policy.action_dist, DiagGaussianDistribution)
        and isinstance(policy.pi_features_extractor, FlattenExtractor)
        and isinstance(policy.observation_space, gym.spaces.Box)
        and not is_image_space(policy.observation_space)
        and isinstance(policy.action_space, gym.spaces.Box)
        and not policy.squash_output
    ):
        return lambda obs: model.predict(obs, deterministic=True)[0]
    obs_space, action_space = policy.observation_space, policy.action_space
    assert isinstance(obs_space, gym.spaces.Box) and isinstance(action_space, gym.spaces.Box)
    policy.set_training_mode(False)
    obs_shape, action_shape = obs_space.shape, action_space.shape
    low, high = action_space.low, action_space.high

    def act(obs: np.ndarray) -> np.ndarray:
        obs = np.array(obs)  # a copy, as predict makes
        if model.policy is not policy or obs.shape != obs_shape or not np.isfinite(obs).all():
            return model.predict(obs, deterministic=True)[0]
        with torch.no_grad():
            x = torch.as_tensor(obs.reshape((1, *obs_shape)), device=policy.device).float()
            mean = policy.action_net(policy.mlp_extractor.forward_actor(policy.pi_features_extractor(x)))
        return np.clip(mean.cpu().numpy().reshape((-1, *action_shape)), low, high).squeeze(axis=0)

    return act


def check_sources(sources: Sequence[Source], observation_space: gym.Space, action_space: gym.Space) -> None:
    """Raise :class:`SpaceMismatchError` for the first source that does not fit the target's spaces.

    The policy's observation and action spaces must equal the target's; a transition model must take the
    target's (flattened) observation size and its action size (Box: the flattened size; Discrete: the number
    of actions). The message names the source and, when it was loaded from disk, the file.
    """
    for src in sources:
        for kind, theirs, ours in (
            ("observation", src.observation_space, observation_space),
            ("action", src.action_space, action_space),
        ):
            if theirs != ours:
                where = f"{src.model_file}: " if src.model_file is not None else ""
                raise SpaceMismatchError(
                    f"{where}source {src.name!r} has {kind} space {theirs}, but the target has {ours}"
                )
        if src.transition_model is not None:
            check_transition_model(src.transition_model, observation_space, action_space, src.transition_file, src.name)


def check_transition_model(
    model: TransitionModel,
    observation_space: gym.Space,
    action_space: gym.Space,
    file: str | os.PathLike[str] | None = None,
    name: str | None = None,
) -> None:
    """Raise :class:`SpaceMismatchError` unless ``model`` takes the observation and action sizes of the spaces.

    The message reads e.g. ``policies/x/transition.pt: transition model takes obs dim 8, action dim 2; the
    env has obs 18, action 2``.
    """
    obs_dim = _flat_size(observation_space)
    if isinstance(action_space, gym.spaces.Discrete):
        fits = model.n_discrete_actions == int(action_space.n)
        env_action = f"{int(action_space.n)} discrete actions"
    else:
        fits = model.n_discrete_actions is None and model.action_dim == _flat_size(action_space)
        env_action = f"action {_flat_size(action_space)}"
    if obs_dim == model.obs_dim and fits:
        return
    theirs = (
        f"{model.n_discrete_actions} discrete actions"
        if model.n_discrete_actions is not None
        else f"action dim {model.action_dim}"
    )
    where = f"{file}: " if file is not None else (f"source {name!r}: " if name else "")
    raise SpaceMismatchError(
        f"{where}transition model takes obs dim {model.obs_dim}, {theirs}; the env has obs {obs_dim}, {env_action}"
    )


def _flat_size(space: gym.Space) -> int:
    """Length of a flattened sample of ``space`` (Box: product of the shape)."""
    if isinstance(space, gym.spaces.Box):
        return int(np.prod(space.shape))
    return int(gym.spaces.flatdim(space))


def validate_weights(weights: SourceWeights, n_sources: int) -> torch.Tensor:
    """Check ``n_sources`` finite, non-negative weights summing to 1; return them as a float32 tensor."""
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.shape != (n_sources,):
        raise ValueError(f"expected {n_sources} weights (one per source), got {w.shape[0]}")
    if n_sources and (not np.all(np.isfinite(w)) or np.any(w < 0) or not np.isclose(w.sum(), 1.0, atol=1e-6)):
        raise ValueError(f"weights must be finite, non-negative and sum to 1, got {w}")
    return torch.as_tensor(w, dtype=torch.float32)


def _read_meta(path: Path) -> dict[str, str]:
    """The JSON object in ``source.json``; :class:`SourceLoadError` naming the file if it is not one."""
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise SourceLoadError(f"cannot read {path}: {err}") from err
    if not isinstance(meta, dict):
        raise SourceLoadError(f"cannot read {path}: expected a JSON object, got {type(meta).__name__}")
    return meta


def _algorithm_name(model: BaseAlgorithm) -> str:
    for algo_name, cls in ALGORITHMS.items():
        if isinstance(model, cls):
            return algo_name
    raise TypeError(f"unsupported source model type {type(model).__name__}; expected one of {list(ALGORITHMS)}")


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
    raise SourceLoadError(f"cannot tell the algorithm of {model_path} from policy module {module!r}; pass algorithm=")
