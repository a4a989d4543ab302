"""Blends that keep a source's strategy whole.

Eq. 5's minimiser for Gaussian sources is the weighted mean of their means (:func:`gaussian_blend`): two
strategies (climb, drive around) blend into a third that does neither. :class:`EpisodeBlend` instead drives
each episode with one source, drawn by weight: the episode follows one strategy, and over episodes the sources
are used in the proportions of the weights (its expected success is ``sum_i w_i success_i``, exactly).
:class:`EpisodeBlendWrapper` draws at every ``reset``. See docs/results/online.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike

from carol.knowledge import Source, deterministic_action

__all__ = ["EpisodeBlend", "EpisodeBlendWrapper", "gaussian_blend"]


def _checked_weights(weights: ArrayLike, n_sources: int) -> np.ndarray:
    """`weights` as float64 probabilities over `n_sources` (ValueError unless finite, >= 0 and summing to 1)."""
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.shape != (n_sources,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.isclose(w.sum(), 1.0):
        raise ValueError(f"weights must be {n_sources} non-negative numbers summing to 1, got {w}")
    return w / w.sum()


def gaussian_blend(sources: Sequence[Source], weights: ArrayLike, obs: np.ndarray) -> np.ndarray:
    """Eq. 5's pointwise minimiser for Gaussian sources: the weighted mean of the sources' deterministic
    actions at `obs` (continuous actions)."""
    w = _checked_weights(weights, len(sources))
    return np.asarray(sum(wi * s.model.predict(obs, deterministic=True)[0] for s, wi in zip(sources, w, strict=True)))


class EpisodeBlend:
    """Acts with one source per episode, drawn by `weights`; ``predict(obs) -> action`` (also callable).

    :meth:`begin_episode` draws the source from a generator seeded by ``(seed, episode_seed)``, so an episode's
    source depends only on the blend's seed and that episode's seed (paired evaluations draw alike)."""

    def __init__(self, sources: Sequence[Source], weights: ArrayLike, seed: int = 0) -> None:
        if not sources:
            raise ValueError("EpisodeBlend needs at least one source")
        self.sources = list(sources)
        self.weights = _checked_weights(weights, len(self.sources))
        self.seed = int(seed)
        self.current: int | None = None
        """The index of the source driving this episode (None before the first draw)."""
        self._acts = [deterministic_action(s.model) for s in self.sources]

    def begin_episode(self, episode_seed: int) -> int:
        """Draw the source of the episode with seed `episode_seed`; returns its index."""
        rng = np.random.default_rng([self.seed, int(episode_seed)])
        self.current = int(rng.choice(len(self.sources), p=self.weights))
        return self.current

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The drawn source's deterministic action at `obs`."""
        if self.current is None:
            raise RuntimeError("call begin_episode() before predict()")
        return np.asarray(self._acts[self.current](obs))

    __call__ = predict


class EpisodeBlendWrapper(gym.Wrapper[Any, Any, Any, Any]):
    """Draws `blend`'s source at every ``reset(seed=...)`` (with no seed: the count of resets so far) and reports
    its index in ``info["blend_source"]``."""

    def __init__(self, env: gym.Env[Any, Any], blend: EpisodeBlend) -> None:
        super().__init__(env)
        self.blend = blend
        self._resets = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        index = self.blend.begin_episode(self._resets if seed is None else seed)
        self._resets += 1
        return obs, {**info, "blend_source": index}
