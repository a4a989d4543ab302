"""Named terrains: the paper's two source tasks, the held-out target that plays the real world, and held-out
targets whose friction changes along the route (a friction map, terrains.friction)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from terrains.friction import FrictionLayout, Split, Stripes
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

SPLIT_BOUNDARY = (-3.5, -2.5)
"""x, metres, of the line where the split presets' surface changes: 2.5-3.5 m past the route's start at
x = -6, so the car meets the second surface 1-2 m before the ridge's steep flank (its crest crosses the route
at x = 0, the flank is steep within about 2 m of it) and must decide there whether to climb or drive around."""
STRIPE_WIDTH = (1.0, 2.0)
"""Width range of the stripe presets' bands, metres: 5-20 control steps at 1-2 m/s."""


@dataclass(frozen=True)
class TerrainPreset:
    """A named family of terrains: one generator kind, a friction range and a pool of geometry seeds.

    Attributes:
        name: preset name used on command lines and in `gymnasium.make(..., terrain=name)`.
        kind: generator kind.
        friction_range: (low, high); an episode's friction is drawn uniformly from it (low == high: fixed).
            With a `friction_layout`, the range its values span.
        seeds: the geometry seeds episodes draw from.
        description: one line for `--help` and tables.
        params: shape parameters overriding the kind's defaults (TerrainSpec.params).
        height_scale: the heightfield's vertical extent, metres (TerrainSpec.height_scale).
        friction_layout: where the wheels feel which friction (terrains.friction); each episode draws a
            friction map from it, and its spec's `friction` (what the rest of the car feels) is the map's
            mean. None: one friction everywhere.
    """

    name: str
    kind: str
    friction_range: tuple[float, float]
    seeds: range
    description: str
    params: tuple[tuple[str, float], ...] = ()
    height_scale: float = TerrainSpec.height_scale
    friction_layout: FrictionLayout | None = None

    def __post_init__(self) -> None:
        low, high = self.friction_range
        if not 0 < low <= high:
            raise ValueError(
                f"preset {self.name!r}: friction range must satisfy 0 < low <= high, got {self.friction_range}"
            )
        if self.friction_layout is not None and (min(self.friction_layout.values),
                                                 max(self.friction_layout.values)) != (low, high):  # fmt: skip
            raise ValueError(f"preset {self.name!r}: friction range must span the layout's values "
                             f"{self.friction_layout.values}, got {self.friction_range}")  # fmt: skip

    @property
    def heldout(self) -> bool:
        """True when the preset draws only from HELDOUT_SEEDS."""
        return self.seeds.start >= HELDOUT_SEEDS.start and self.seeds.stop <= HELDOUT_SEEDS.stop

    def draw_friction(self, rng: np.random.Generator, spec: TerrainSpec) -> TerrainSpec:
        """`spec` with an episode's friction (dimensionless): uniform in `friction_range`, or its value without a
        draw when the range is one value; with a `friction_layout`, a friction map drawn from it and the map's
        mean. The only place a preset's friction is drawn."""
        if self.friction_layout is not None:
            grid = self.friction_layout.draw(rng, spec)
            return spec.replace(friction=float(grid.mean()), friction_map=grid)
        low, high = self.friction_range
        return spec.replace(friction=low if low == high else float(rng.uniform(low, high)), friction_map=())

    def sample_spec(self, rng: np.random.Generator) -> TerrainSpec:
        """A spec with a geometry seed drawn from `seeds`, then its friction from `draw_friction`."""
        seed = int(self.seeds[int(rng.integers(len(self.seeds)))])
        return self.draw_friction(rng, self.spec(seed=seed))

    def spec(self, seed: int, friction: float | None = None) -> TerrainSpec:
        """The spec of geometry `seed` with one friction everywhere (default: the middle of the range)."""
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
        TerrainPreset(
            "rock-train",
            "rock",
            (0.57, 0.73),
            TRAINING_SEEDS,
            "the rock field's training pool: its generator and friction range on training geometry seeds (what the "
            "trained-on-target ceiling policy learns on; disjoint from the held-out rock)",
        ),
        TerrainPreset(
            "ridge-concrete-grass",
            "ridge",
            (0.4, 0.9),
            HELDOUT_SEEDS,
            "held-out target: the ridge route on concrete (0.9) up to a line 2.5-3.5 m past the start, grass "
            "(0.4) beyond it, ridge included",
            friction_layout=Split(0.9, 0.4, SPLIT_BOUNDARY),
        ),
        TerrainPreset(
            "ridge-grass-concrete",
            "ridge",
            (0.4, 0.9),
            HELDOUT_SEEDS,
            "held-out target: the ridge route on grass (0.4) up to a line 2.5-3.5 m past the start, concrete "
            "(0.9) beyond it, ridge included",
            friction_layout=Split(0.4, 0.9, SPLIT_BOUNDARY),
        ),
        TerrainPreset(
            "ridge-patches",
            "ridge",
            (0.4, 0.9),
            HELDOUT_SEEDS,
            "held-out target: the ridge route across bands 1-2 m wide alternating between concrete (0.9) and "
            "grass (0.4)",
            friction_layout=Stripes((0.9, 0.4), STRIPE_WIDTH),
        ),
        TerrainPreset(
            "rock-patches",
            "rock",
            (0.4, 0.9),
            HELDOUT_SEEDS,
            "held-out target: the rock field across bands 1-2 m wide alternating between concrete (0.9) and "
            "grass (0.4)",
            friction_layout=Stripes((0.9, 0.4), STRIPE_WIDTH),
        ),
    )
}
"""The named presets. `rock` and the friction-map presets are held out: their geometry seeds never appear in
training."""
CARD_PRESETS = ("concrete", "grass", "rock")
"""The presets a source's model card evaluates it on: the two source tasks and the held-out rock field."""


def get_preset(name: str) -> TerrainPreset:
    """The preset called `name`; ValueError listing the choices otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown terrain {name!r}; choose one of: {', '.join(PRESETS)}") from None
