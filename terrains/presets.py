"""Named terrains: the paper's two source tasks and the held-out target that plays the real world."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from terrains.spec import TerrainSpec

TRAINING_SEEDS = range(0, 1_000_000)
"""Geometry seeds any training (policies, transition models, encoder) may use."""

HELDOUT_SEEDS = range(1_000_000, 2_000_000)
"""Geometry seeds reserved for held-out evaluation; disjoint from TRAINING_SEEDS."""

FRICTION_PRIORS: dict[str, tuple[float, float]] = {
    "rock": (0.65, 0.08),
    "concrete": (0.85, 0.08),
    "grass": (0.36, 0.07),
    "gravel": (0.55, 0.10),
    "dirt": (0.60, 0.10),
    "clay": (0.60, 0.05),
    "wood": (0.45, 0.06),
}
"""(mean, std) of tire-terrain friction per surface material, from the paper's lab setup (verti_bench);
for kinds still to be added (gravel, dirt, clay, mud-like) and for friction sweeps."""


@dataclass(frozen=True)
class TerrainPreset:
    """A named family of terrains: one generator kind, a friction range and a pool of geometry seeds.

    Attributes:
        name: preset name used on command lines and in `gymnasium.make(..., terrain=name)`.
        kind: generator kind.
        friction_range: (low, high); an episode's friction is drawn uniformly from it (low == high: fixed).
        seeds: the geometry seeds episodes draw from.
        description: one line for `--help` and tables.
        params: shape parameters overriding the kind's defaults (TerrainSpec.params).
        height_scale: the heightfield's vertical extent, metres (TerrainSpec.height_scale).
    """

    name: str
    kind: str
    friction_range: tuple[float, float]
    seeds: range
    description: str
    params: tuple[tuple[str, float], ...] = ()
    height_scale: float = TerrainSpec.height_scale

    def __post_init__(self) -> None:
        low, high = self.friction_range
        if not 0 < low <= high:
            raise ValueError(
                f"preset {self.name!r}: friction range must satisfy 0 < low <= high, got {self.friction_range}"
            )

    @property
    def heldout(self) -> bool:
        """True when the preset draws only from HELDOUT_SEEDS."""
        return self.seeds.start >= HELDOUT_SEEDS.start and self.seeds.stop <= HELDOUT_SEEDS.stop

    def draw_friction(self, rng: np.random.Generator) -> float:
        """An episode's friction (dimensionless): uniform in `friction_range`, or its value without a draw
        when the range is one value. The only place a preset's friction is drawn."""
        low, high = self.friction_range
        return low if low == high else float(rng.uniform(low, high))

    def sample_spec(self, rng: np.random.Generator) -> TerrainSpec:
        """A spec with a geometry seed drawn from `seeds`, then its friction from `draw_friction`."""
        seed = int(self.seeds[int(rng.integers(len(self.seeds)))])
        return self.spec(seed=seed, friction=self.draw_friction(rng))

    def spec(self, seed: int, friction: float | None = None) -> TerrainSpec:
        """The spec of geometry `seed` (friction defaults to the middle of the range)."""
        mu = friction if friction is not None else sum(self.friction_range) / 2
        return TerrainSpec(kind=self.kind, seed=seed, friction=mu, params=self.params, height_scale=self.height_scale)


PRESETS: dict[str, TerrainPreset] = {
    p.name: p
    for p in (
        TerrainPreset(
            "concrete",
            "ridge",
            (0.9, 0.9),
            TRAINING_SEEDS,
            "source task: a 26-30 degree ridge across the route, friction 0.9 (the car climbs over it, and tips in "
            "hard turns at speed)",
        ),
        TerrainPreset(
            "grass",
            "ridge",
            (0.4, 0.4),
            TRAINING_SEEDS,
            "source task: the same ridges, friction 0.4 (the car slides back down the flank and must drive around)",
        ),
        TerrainPreset(
            "rock",
            "rock",
            (0.57, 0.73),
            HELDOUT_SEEDS,
            "held-out target (the 'real world'): the ridge among rocks and boulders, friction U[0.57, 0.73]",
        ),
    )
}
"""The named presets. `rock` is held out: its geometry seeds never appear in training."""


def get_preset(name: str) -> TerrainPreset:
    """The preset called `name`; ValueError listing the choices otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown terrain {name!r}; choose one of: {', '.join(PRESETS)}") from None
