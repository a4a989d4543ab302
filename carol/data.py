"""Transition data: the (s, a, s') triples that context is built from."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

__all__ = ["Transitions", "collect_transitions"]


@dataclass(frozen=True)
class Transitions:
    """A batch of (s, a, s') triples; ``actions`` is (N,) for discrete actions, else (N, act_dim).

    ``episode_lengths`` (optional) splits the rows into consecutive episodes (positive, summing to N), as
    :func:`carol.weight_interval` resamples them; None when the boundaries are unknown.
    """

    obs: np.ndarray
    actions: np.ndarray
    next_obs: np.ndarray
    episode_lengths: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        n = len(self.obs)
        if len(self.actions) != n or len(self.next_obs) != n:
            raise ValueError(
                f"Transitions need equal lengths, got obs {len(self.obs)}, actions {len(self.actions)}, "
                f"next_obs {len(self.next_obs)}"
            )
        if np.shape(self.obs) != np.shape(self.next_obs):
            raise ValueError(f"obs shape {np.shape(self.obs)} != next_obs shape {np.shape(self.next_obs)}")
        if self.episode_lengths is not None:
            lengths = tuple(int(k) for k in self.episode_lengths)
            if any(k < 1 for k in lengths) or sum(lengths) != n:
                raise ValueError(f"episode_lengths must be positive and sum to the {n} transitions, got {lengths}")
            object.__setattr__(self, "episode_lengths", lengths)

    def __len__(self) -> int:
        return len(self.obs)

    @classmethod
    def concatenate(cls, parts: list[Transitions]) -> Transitions:
        """One batch holding `parts` in order (e.g. the episodes of one collection); its episode lengths are
        the parts' in order when every part has them, else None."""
        if not parts:
            raise ValueError("Transitions.concatenate needs at least one part")
        fields = ("obs", "actions", "next_obs")
        obs, actions, next_obs = (np.concatenate([getattr(p, f) for p in parts]) for f in fields)
        known = all(p.episode_lengths is not None for p in parts)
        lengths = tuple(k for p in parts for k in (p.episode_lengths or ())) if known else None
        return cls(obs, actions, next_obs, episode_lengths=lengths)

    @classmethod
    def coerce(cls, data: Transitions | tuple[np.ndarray, np.ndarray, np.ndarray]) -> Transitions:
        """Accept a ``Transitions`` or an ``(obs, actions, next_obs)`` tuple."""
        if isinstance(data, Transitions):
            return data
        obs, actions, next_obs = data
        return cls(np.asarray(obs), np.asarray(actions), np.asarray(next_obs))


def collect_transitions(
    env: gym.Env,
    n_steps: int,
    *,
    policy: Callable[[np.ndarray], np.ndarray] | None = None,
    seed: int = 0,
    keep: Callable[[np.ndarray, np.ndarray, bool], bool] | None = None,
) -> Transitions:
    """Step ``env`` for ``n_steps`` with ``policy`` (uniform random actions if None) and record (s, a, s').

    ``s'`` is the true next observation, also at episode ends (never the reset observation). With ``keep``,
    only the steps where ``keep(s, s', terminated)`` is true are recorded (still ``n_steps`` env steps).
    ``episode_lengths`` counts the recorded rows per episode (the last one possibly cut by ``n_steps``;
    episodes with no recorded row are left out).
    """
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    lengths = [0]
    for _ in range(n_steps):
        action = env.action_space.sample() if policy is None else np.asarray(policy(obs))
        next_obs, _, terminated, truncated, _ = env.step(action)
        if keep is None or keep(obs, next_obs, terminated):
            rows.append((np.asarray(obs), np.asarray(action), np.asarray(next_obs)))
            lengths[-1] += 1
        if terminated or truncated:
            obs = env.reset()[0]
            lengths.append(0)
        else:
            obs = next_obs
    if not rows:
        raise ValueError(f"no transition of {n_steps} steps was kept")
    obs_a, act_a, next_a = (np.stack(col) for col in zip(*rows, strict=True))
    kept = tuple(k for k in lengths if k > 0)
    return Transitions(obs_a.astype(np.float32), act_a, next_a.astype(np.float32), episode_lengths=kept)
