"""Seed-level statistics of experiment results: bootstrap confidence intervals of a mean over seeds and of a
paired difference (the same seeds and evaluation episodes for both methods)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["MIN_SEEDS_FOR_VERDICT", "Interval", "bootstrap_mean", "paired_difference", "t_interval", "verdict"]

BOOTSTRAP_RESAMPLES = 10_000
"""Bootstrap resamples per interval."""

MIN_SEEDS_FOR_VERDICT = 5
"""Fewest seeds from which `verdict` reads a claim. A percentile bootstrap interval over n seeds excludes 0
whenever all n paired differences share a sign, which without any effect happens with probability 2^(1-n):
50%, 25%, 12.5% for 2, 3, 4 seeds, 6.25% for 5. Five is also the experiments' protocol minimum."""


@dataclass(frozen=True)
class Interval:
    """A mean over seeds with its interval (percentile bootstrap: `bootstrap_mean`; Student-t: `t_interval`)."""

    mean: float
    low: float
    high: float
    n: int
    """Number of seeds."""
    level: float = 0.95

    @property
    def excludes_zero(self) -> bool:
        """True when the interval lies entirely above or entirely below 0."""
        return self.low > 0 or self.high < 0

    def to_dict(self) -> dict[str, float]:
        return {"mean": self.mean, "low": self.low, "high": self.high, "n": self.n, "level": self.level}


def bootstrap_mean(
    per_seed: Sequence[float] | np.ndarray,
    level: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = 0,
) -> Interval:
    """The mean of `per_seed` (one value per seed, e.g. a method's success rate over its evaluation episodes)
    with the percentile bootstrap interval at `level`: seeds are resampled with replacement, so the interval
    reflects the spread between seeds, not between episodes. Deterministic for a fixed `seed`. One seed gives
    the degenerate interval [mean, mean]."""
    values = np.asarray(per_seed, dtype=np.float64)
    if values.ndim != 1 or len(values) == 0:
        raise ValueError(f"need a non-empty 1-D sequence of per-seed values, got shape {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"per-seed values must be finite, got {values}")
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1), got {level}")
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, len(values), size=(resamples, len(values)))].mean(axis=1)
    tail = (1 - level) / 2
    low, high = np.quantile(means, [tail, 1 - tail])
    return Interval(float(values.mean()), float(low), float(high), len(values), level)


def t_interval(values: Sequence[float] | np.ndarray, level: float = 0.95) -> Interval | None:
    """The mean of `values` (one per seed or episode) with its Student-t interval at `level`: mean -+
    t_{(1+level)/2, n-1} s / sqrt(n), s the sample standard deviation. None with fewer than 2 values."""
    from scipy import stats

    x = np.asarray(values, dtype=np.float64)
    if len(x) < 2:
        return None
    mean = float(x.mean())
    half = float(stats.t.ppf((1 + level) / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return Interval(mean, mean - half, mean + half, len(x), level)


def paired_difference(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray,
    level: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = 0,
) -> Interval:
    """`bootstrap_mean` of a[i] - b[i]: the difference of two methods measured on the same seeds (and the same
    evaluation episodes within each seed), resampled by seed so that the pairing is kept."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"paired values need the same shape, got {a.shape} and {b.shape}")
    return bootstrap_mean(a - b, level, resamples, seed)


def verdict(diff: Interval | None, higher_is_better: bool = True, min_seeds: int = MIN_SEEDS_FOR_VERDICT) -> str:
    """A claim read from the interval of a paired difference: 'supported' when it lies on the better side of 0,
    'contradicted' when on the worse side, 'undecided' when it contains 0, rests on fewer than `min_seeds`
    seeds (MIN_SEEDS_FOR_VERDICT), or there is no interval."""
    if diff is None or diff.n < min_seeds:
        return "undecided"
    better = diff.low > 0 if higher_is_better else diff.high < 0
    worse = diff.high < 0 if higher_is_better else diff.low > 0
    return "supported" if better else "contradicted" if worse else "undecided"
