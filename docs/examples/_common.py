"""What the worked examples share: an adapted policy against each source's own policy (SK) on the same seeds."""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
from stable_baselines3.common.base_class import BaseAlgorithm

import carol


def compare_with_sk(
    adapted: carol.Source | BaseAlgorithm, sources: Sequence[carol.Source], target: gym.Env, seeds: Sequence[int],
    label: str = "CARoL",
) -> tuple[carol.Evaluation, dict[str, carol.Evaluation]]:
    """(the adapted policy's evaluation, SK's per source) on `target` from reset seeds `seeds`; prints each paired
    difference of returns with its 95% interval (over episodes: one training seed)."""
    ours = carol.evaluate_source(adapted, target, seeds)
    sk = {s.name: carol.evaluate_source(s, target, seeds) for s in sources}
    for name, ev in sk.items():
        diff = carol.paired_difference(ours.returns, ev.returns)
        print(f"{label} {ours.mean:.0f} vs SK {name} {ev.mean:.0f}: {diff.mean:+.0f} [{diff.low:+.0f}, "
              f"{diff.high:+.0f}]")  # fmt: skip
    return ours, sk
