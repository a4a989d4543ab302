"""The off-road benchmark's protocol: its held-out targets, the settings of every run, one folder per target.

    python -m offroad_sim.benchmark run      # every (target, pipeline seed) unit, resumable
    python -m offroad_sim.benchmark report   # the tables with seed-level bootstrap CIs

A target's folder has the layout of an `adapt` run folder (parts/seed<k>/<unit>.json, models/), so each
finished unit (a seed's context weights, one SK evaluation, one adapted method) is one file written
atomically, and a rerun continues where the last one stopped.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from offroad_sim.adaptation.config import AdaptConfig


@dataclass(frozen=True)
class Target:
    """A held-out target of the benchmark."""

    name: str
    terrain: str
    """Terrain preset (geometry from its held-out seeds)."""
    friction: float | None
    """Fixed friction, or None for the preset's per-episode draw."""
    seeds: tuple[int, ...]
    """Pipeline seeds."""
    description: str

    @property
    def friction_centre(self) -> float:
        """The friction friction-linear weights are given: the fixed value, or the middle of the preset's range."""
        from terrains import get_preset

        return self.friction if self.friction is not None else sum(get_preset(self.terrain).friction_range) / 2


TARGETS: dict[str, Target] = {
    t.name: t
    for t in (
        Target("rock-field", "rock", None, tuple(range(10)),
               "the paper's real-world field: rocks, boulders and a ridge, friction U[0.57, 0.73] per episode"),
        Target("rock-0.45", "rock", 0.45, tuple(range(5)), "the same field at friction 0.45 (near grass, 0.4)"),
        Target("rock-0.85", "rock", 0.85, tuple(range(5)), "the same field at friction 0.85 (near concrete, 0.9)"),
    )
}  # fmt: skip
"""The three rock targets: the paper's (its friction range centres on the sources' midpoint, so the right
weights are about 0.5 / 0.5) and one near each source (where the weights have a clear right answer)."""

PROTOCOL = AdaptConfig(eval_episodes=100, lfs_multiplier=10, plus=True, friction_linear=True)
"""Every target's settings apart from terrain and friction: the paper's budget (10 iterations x 8 episodes),
CARoL, CARoL+, PD, LfS, LfS x10 and friction-linear weights, 100 evaluation episodes per method and seed (the same reset
seeds for every method)."""


def target_config(target: Target, long_baseline: bool = True) -> AdaptConfig:
    """PROTOCOL on `target`; without `long_baseline`, without LfS at PROTOCOL.lfs_multiplier times the budget
    (which costs as much as all the other methods together: the benchmark runs it after them)."""
    config = dataclasses.replace(PROTOCOL, target=target.terrain, friction=target.friction)
    return config if long_baseline else dataclasses.replace(config, lfs_multiplier=0)


def target_folder(out: Path, target: Target) -> Path:
    """Where `target`'s parts and models live under the benchmark folder `out`."""
    return out / target.name
