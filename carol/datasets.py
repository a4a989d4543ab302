"""Context data from recorded trials: a Minari dataset or a plain ``.npz`` file -> checked :class:`Transitions`.

Minari (Farama's offline-RL dataset format) stores each episode as T + 1 observations and T actions; the
transitions are (observations[t], actions[t], observations[t + 1]). Datasets are looked up by id
(``namespace/name-v0``) under ``$MINARI_DATASETS_PATH`` (default ``~/.minari/datasets``).

The plain format is one ``.npz`` (no pickled objects) in one of two layouts:

- flat: ``obs`` (N, *obs_shape), ``actions`` (N,) or (N, act_dim), ``next_obs`` like ``obs``, and optionally
  ``episode_lengths`` (positive ints summing to N; without it the rows count as one episode);
- per episode: ``observations`` (sum(T_i + 1), *obs_shape), each episode's T_i + 1 observations one after
  the other, ``actions`` (sum(T_i), ...) and ``episode_lengths`` (T_i), as Minari lays out one episode.

:func:`check_context_data` checks the result against the sources' spaces; every error is a
:class:`DatasetError` whose message names the offending field.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from carol.data import Transitions

__all__ = [
    "MIN_TRANSITIONS",
    "ContextData",
    "DatasetError",
    "check_context_data",
    "load_context_data",
    "minari_transitions",
    "npz_transitions",
]

MIN_TRANSITIONS = 50
"""Fewest transitions :func:`check_context_data` accepts by default: below it the variance that normalises
eq. 3 and the bootstrap over episodes rest on too few samples to mean anything."""


class DatasetError(ValueError):
    """Context data that cannot be used; the message names the field (``obs``, ``actions``, ...)."""


@dataclass(frozen=True)
class ContextData:
    """Recorded context: the transitions (with episode boundaries) and what the dataset declares."""

    transitions: Transitions
    observation_space: gym.Space[Any] | None = None
    """The dataset's declared observation space (Minari); None for a plain file."""
    action_space: gym.Space[Any] | None = None
    """The dataset's declared action space (Minari); None for a plain file."""
    metadata: dict[str, Any] = field(default_factory=dict)
    """The dataset's metadata (Minari), e.g. an ``observation_layout``; empty for a plain file."""

    @property
    def episodes(self) -> int:
        """Number of episodes the transitions come from."""
        lengths = self.transitions.episode_lengths
        return 1 if lengths is None else len(lengths)


def load_context_data(dataset: str | os.PathLike[str]) -> ContextData:
    """A ``.npz`` file (by its suffix) or a local Minari dataset id; DatasetError when neither can be read."""
    if str(dataset).lower().endswith(".npz"):
        return ContextData(npz_transitions(dataset))
    import minari

    try:
        loaded = minari.load_dataset(str(dataset))
    except (FileNotFoundError, ValueError) as err:
        raise DatasetError(f"dataset {str(dataset)!r}: no such local Minari dataset or .npz file ({err})") from err
    spaces = loaded.observation_space, loaded.action_space
    return ContextData(minari_transitions(loaded), *spaces, metadata=dict(loaded.storage.metadata))


def minari_transitions(dataset: Any) -> Transitions:
    """The (s, a, s') of every episode of a ``minari.MinariDataset`` in order, with their episode lengths."""
    obs, actions, nxt, lengths = [], [], [], []
    for episode in dataset.iterate_episodes():
        if not isinstance(episode.observations, np.ndarray) or not isinstance(episode.actions, np.ndarray):
            raise DatasetError("observations: only array (Box or Discrete) observations and actions are supported")
        if len(episode) == 0:
            continue
        obs.append(episode.observations[:-1])
        nxt.append(episode.observations[1:])
        actions.append(episode.actions)
        lengths.append(len(episode))
    if not lengths:
        raise DatasetError("transitions: the dataset holds no step")
    return _transitions(np.concatenate(obs), np.concatenate(actions), np.concatenate(nxt), lengths)


def npz_transitions(path: str | os.PathLike[str]) -> Transitions:
    """The transitions of a plain ``.npz`` file in either layout of the module docstring."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    except (OSError, ValueError) as err:
        raise DatasetError(f"dataset {path}: not a readable .npz file ({err})") from err
    if "observations" in arrays:
        return _per_episode(arrays)
    for key in ("obs", "actions", "next_obs"):
        if key not in arrays:
            raise DatasetError(f"{key}: missing from {path} (expected obs, actions, next_obs or observations)")
    lengths = arrays.get("episode_lengths", np.asarray([len(arrays["obs"])]))
    return _transitions(arrays["obs"], arrays["actions"], arrays["next_obs"], lengths)


def _per_episode(arrays: dict[str, np.ndarray]) -> Transitions:
    """Split Minari-style concatenated episodes (T_i + 1 observations, T_i actions each) into transitions."""
    for key in ("actions", "episode_lengths"):
        if key not in arrays:
            raise DatasetError(f"{key}: missing (the per-episode layout needs observations, actions, episode_lengths)")
    observations, lengths = arrays["observations"], _lengths(arrays["episode_lengths"])
    if len(observations) != int(lengths.sum()) + len(lengths):
        raise DatasetError(
            f"observations: {len(observations)} rows, expected {int(lengths.sum()) + len(lengths)} "
            "(T_i + 1 per episode of episode_lengths)"
        )
    ends = np.cumsum(lengths + 1)
    first = np.concatenate([[0], ends[:-1]])
    obs_rows = np.concatenate([np.arange(s, e - 1) for s, e in zip(first, ends, strict=True)])
    return _transitions(observations[obs_rows], arrays["actions"], observations[obs_rows + 1], lengths)


def _lengths(values: np.ndarray) -> np.ndarray:
    """`values` as positive int64 episode lengths (DatasetError naming episode_lengths otherwise)."""
    array = np.asarray(values)
    if array.ndim != 1 or len(array) == 0 or not np.issubdtype(array.dtype, np.integer) or np.any(array < 1):
        raise DatasetError(f"episode_lengths: expected a non-empty 1-D array of positive integers, got {array!r}")
    return array.astype(np.int64)


def _transitions(obs: np.ndarray, actions: np.ndarray, nxt: np.ndarray, lengths: Any) -> Transitions:
    """The arrays as Transitions, their length mismatches as a DatasetError naming the field."""
    sizes = _lengths(np.asarray(lengths))
    for key, array in (("actions", actions), ("next_obs", nxt)):
        if len(array) != len(obs):
            raise DatasetError(f"{key}: {len(array)} rows, but obs has {len(obs)}")
    if int(sizes.sum()) != len(obs):
        raise DatasetError(f"episode_lengths: sum to {int(sizes.sum())}, but there are {len(obs)} transitions")
    if np.shape(obs) != np.shape(nxt):
        raise DatasetError(f"next_obs: shape {np.shape(nxt)} differs from obs {np.shape(obs)}")
    return Transitions(obs, actions, nxt, episode_lengths=tuple(int(k) for k in sizes))


def check_context_data(
    data: ContextData,
    observation_space: gym.Space[Any],
    action_space: gym.Space[Any],
    *,
    min_transitions: int = MIN_TRANSITIONS,
) -> None:
    """Raise :class:`DatasetError` (naming the field) unless ``data`` fits the sources' spaces: at least
    ``min_transitions`` rows; a declared observation space of the sources' shape and bounds; real-valued,
    finite ``obs``/``next_obs`` of the sources' observation shape; actions of the sources' shape and dtype
    kind, finite and within the action space (Box bounds, or 0 <= a < n for Discrete)."""
    t = data.transitions
    if len(t) < min_transitions:
        raise DatasetError(f"transitions: {len(t)}, fewer than the {min_transitions} needed")
    if data.observation_space is not None:
        _check_declared_layout(data.observation_space, observation_space)
    shape = tuple(observation_space.shape or ())
    for key in ("obs", "next_obs"):
        _check_real(key, getattr(t, key), shape)
    _check_actions(np.asarray(t.actions), action_space)


def _check_declared_layout(declared: gym.Space[Any], expected: gym.Space[Any]) -> None:
    """The dataset's observation space must have the sources' shape and (Box) bounds."""
    if declared.shape != expected.shape:
        raise DatasetError(
            f"observation_space: the dataset's shape {declared.shape} does not match the sources' {expected.shape}"
        )
    if isinstance(declared, gym.spaces.Box) and isinstance(expected, gym.spaces.Box):
        if not (np.array_equal(declared.low, expected.low) and np.array_equal(declared.high, expected.high)):
            raise DatasetError("observation_space: the dataset's bounds differ from the sources' (another layout?)")


def _check_real(key: str, values: np.ndarray, shape: tuple[int, ...]) -> None:
    """`values` must be (N, *shape), real-valued and finite."""
    array = np.asarray(values)
    if array.shape[1:] != shape:
        raise DatasetError(f"{key}: rows of shape {array.shape[1:]}, but the sources observe {shape}")
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise DatasetError(f"{key}: dtype {array.dtype} is not real-valued")
    bad = ~np.isfinite(array.reshape(len(array), -1)).all(axis=1)
    if bad.any():
        raise DatasetError(f"{key}: {int(bad.sum())} rows hold NaN or inf (first: row {int(np.argmax(bad))})")


def _check_actions(actions: np.ndarray, space: gym.Space[Any]) -> None:
    """Actions must fit `space`: Box (shape, finite, within bounds) or Discrete (integers in [0, n))."""
    if isinstance(space, gym.spaces.Discrete):
        flat = actions.reshape(len(actions), -1)
        if flat.shape[1] != 1 or not np.issubdtype(actions.dtype, np.integer):
            raise DatasetError(
                f"actions: expected one integer per row for {space}, got {actions.dtype} {actions.shape}"
            )
        out = (flat[:, 0] < space.start) | (flat[:, 0] >= space.start + space.n)
    elif isinstance(space, gym.spaces.Box):
        _check_real("actions", actions, tuple(space.shape))
        flat = actions.reshape(len(actions), -1)
        tol = 1e-6
        out = ((flat < space.low.reshape(-1) - tol) | (flat > space.high.reshape(-1) + tol)).any(axis=1)
    else:
        raise DatasetError(f"actions: action space {space} is not supported (Box or Discrete)")
    if out.any():
        raise DatasetError(f"actions: {int(out.sum())} rows outside {space} (first: row {int(np.argmax(out))})")
