"""The frozen description of one procedural terrain: geometry, surface friction and seed."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

MIN_CELLS_PER_SIDE = 16
"""Smallest accepted heightmap side (cells); below this a map cannot hold any feature."""

MAX_FRICTION = 2.0
"""Largest accepted sliding-friction coefficient (dimensionless)."""


class TerrainSpecError(ValueError):
    """A TerrainSpec field has a value that cannot describe a terrain."""


@dataclass(frozen=True)
class TerrainSpec:
    """Everything needed to regenerate one terrain bit for bit.

    Attributes:
        kind: generator name (see `terrains.generators.GENERATORS`), e.g. "rock", "grass", "concrete".
        size_x: extent along world x in metres (the map spans [-size_x/2, size_x/2]).
        size_y: extent along world y in metres.
        cell_size: grid spacing in metres; the map has round(size/cell_size) + 1 samples per side.
        height_scale: the largest elevation in metres the heightfield can represent (its vertical extent);
            generators keep their output inside [0, height_scale].
        friction: tire-terrain sliding friction coefficient (dimensionless, in (0, 2]).
        seed: geometry seed; the same spec always gives the same heightmap.
        params: kind-specific shape parameters overriding the generator's defaults (see each generator's
            docstring); given as a mapping, stored as a sorted tuple of (name, value) pairs so the spec is
            hashable.
    """

    kind: str
    size_x: float = 20.0
    size_y: float = 20.0
    cell_size: float = 0.05
    height_scale: float = 2.0
    friction: float = 0.8
    seed: int = 0
    params: tuple[tuple[str, float], ...] | Mapping[str, float] = ()

    def __post_init__(self) -> None:
        pairs = self.params.items() if isinstance(self.params, Mapping) else self.params
        object.__setattr__(self, "params", tuple(sorted((str(k), float(v)) for k, v in pairs)))
        self._validate()

    def _validate(self) -> None:
        from terrains.generators import GENERATORS  # local import: generators imports this module

        if self.kind not in GENERATORS:
            raise TerrainSpecError(f"unknown terrain kind {self.kind!r}; choose one of {sorted(GENERATORS)}")
        for name in ("size_x", "size_y", "cell_size", "height_scale"):
            value = getattr(self, name)
            if not value > 0:
                raise TerrainSpecError(f"{name} must be positive (metres), got {value!r}")
        if not 0.0 < self.friction <= MAX_FRICTION:
            raise TerrainSpecError(f"friction must lie in (0, {MAX_FRICTION}], got {self.friction!r}")
        if min(self.shape) < MIN_CELLS_PER_SIDE:
            raise TerrainSpecError(
                f"resolution too small: {self.shape[1]} x {self.shape[0]} cells "
                f"(size {self.size_x} x {self.size_y} m at {self.cell_size} m/cell); "
                f"need at least {MIN_CELLS_PER_SIDE} per side"
            )
        if not isinstance(self.seed, int) or self.seed < 0:
            raise TerrainSpecError(f"seed must be a non-negative integer, got {self.seed!r}")
        unknown = {name for name, _ in self.params} - set(GENERATORS[self.kind].defaults)
        if unknown:
            raise TerrainSpecError(
                f"unknown parameter(s) {sorted(unknown)} for kind {self.kind!r}; "
                f"known: {sorted(GENERATORS[self.kind].defaults)}"
            )

    @property
    def shape(self) -> tuple[int, int]:
        """Heightmap shape (rows along y, columns along x)."""
        return (round(self.size_y / self.cell_size) + 1, round(self.size_x / self.cell_size) + 1)

    def resolved_params(self) -> dict[str, float]:
        """The generator's defaults overridden by `params`."""
        from terrains.generators import GENERATORS

        return {**GENERATORS[self.kind].defaults, **dict(self.params)}

    def replace(self, **changes: Any) -> TerrainSpec:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def geometry_key(self) -> str:
        """Hex digest of every field that shapes the heightmap (friction excluded): the cache key."""
        fields = {
            "kind": self.kind,
            "size_x": self.size_x,
            "size_y": self.size_y,
            "cell_size": self.cell_size,
            "height_scale": self.height_scale,
            "seed": self.seed,
            "params": self.resolved_params(),
        }
        return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()[:24]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (inverse of `from_dict`)."""
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        data["params"] = dict(self.params)
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TerrainSpec:
        """Build a spec from `to_dict` output."""
        return cls(**data)
