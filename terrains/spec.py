"""The frozen description of one procedural terrain: geometry, surface friction and seed."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from terrains.generators import GENERATORS

MIN_CELLS_PER_SIDE = 16
"""Smallest accepted heightmap side (cells); below this a map cannot hold any feature."""

MIN_FRICTION = 0.05
"""Smallest accepted sliding-friction coefficient (dimensionless; about wet ice).

Measured with `python -m benchmarks.physics_stability --frictions ...` (per preset and friction: 100
resets, each followed by up to 100 random steps; table in docs/soak.md): at 1e-6 (MuJoCo clamps friction
to mjMINMU = 1e-5) 81-88 % of resets diverge while the car settles, at 1e-4 16-23 % (a BADQACC auto-reset,
or, with no warning at all, the car flung off the map or through the terrain); at 1e-3, 2e-3, 5e-3, 0.01,
0.02, 0.05, 0.1 and 2 there is no divergence, warning or lost car. Cause: the pyramidal friction cone
(MuJoCo's default, used here) gives each pyramid edge the regulariser R = 2 mu^2 (1 + mu^2) R0 / impratio,
so the edge stiffness D = 1/R grows as 1/mu^2 (settling on grass: efc_D up to 25 at mu 0.4, 1.9e3 at 0.05,
4.7e4 at 0.01, 2.8e11 at 1e-5) while the edge Jacobians J_n +- mu J_t become collinear; the Newton solve
is then ill-conditioned and returns accelerations of 1e8-1e10 (MuJoCo flags only |qacc| > 1e10). The
elliptic cone and the PGS solver settle without divergence at any mu. 0.05 keeps a 20x margin over the
smallest friction measured clean (1e-3) and 500x over the largest that diverged (1e-4).
"""

MAX_FRICTION = 2.0
"""Largest accepted sliding-friction coefficient (dimensionless)."""

FrictionMap = tuple[tuple[float, ...], ...]
"""A friction map as a spec holds it: rows (along y) of per-cell frictions (along x); () for none."""


class TerrainSpecError(ValueError):
    """A TerrainSpec field has a value that cannot describe a terrain."""


def _is_real(value: Any) -> bool:
    """True for int, float and numpy real scalars; False for bools, strings, complex and everything else."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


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
        friction: tire-terrain sliding friction coefficient (dimensionless, in [MIN_FRICTION, MAX_FRICTION]
            = [0.05, 2]).
        seed: geometry seed; the same spec always gives the same heightmap.
        params: kind-specific shape parameters overriding the generator's defaults (see each generator's
            docstring); given as a mapping, stored as a sorted tuple of (name, value) pairs so the spec is
            hashable.
        friction_map: per-cell tire-ground friction under the wheels (dimensionless, each in [MIN_FRICTION,
            MAX_FRICTION]), a 2-D grid of (rows, cols) cells spanning the map's extent: cell (i, j) covers
            x in [-size_x/2 + j size_x/cols, -size_x/2 + (j+1) size_x/cols) and y likewise with i and rows
            (row 0 at -size_y/2); at most the heightmap's samples per side. Given as any nested sequence
            or array, stored as a tuple of row tuples. Empty (the default, or None): the wheels feel `friction`
            everywhere. With a map, `friction` is what every other part of the car feels on the ground
            (see terrains.friction).

    Raises TerrainSpecError naming the field for: an unknown kind; a size, cell size, height scale or
    friction that is not a finite real number (bools included); non-positive sizes; friction outside
    [MIN_FRICTION, MAX_FRICTION]; fewer than MIN_CELLS_PER_SIDE cells per side; a seed that is not a
    non-negative int (bools and numpy integers included); an unknown parameter, a parameter value that is
    not a finite real number, or one outside the generator's declared range (`Generator.check`); a friction
    map that is not a 2-D grid of finite numbers in [MIN_FRICTION, MAX_FRICTION] or has more cells per side
    than the heightmap has samples.
    """

    kind: str
    size_x: float = 20.0
    size_y: float = 20.0
    cell_size: float = 0.05
    height_scale: float = 4.0
    friction: float = 0.8
    seed: int = 0
    params: tuple[tuple[str, float], ...] | Mapping[str, float] = ()
    friction_map: FrictionMap | Any = ()

    def __post_init__(self) -> None:
        pairs = self.params.items() if isinstance(self.params, Mapping) else self.params
        converted = []
        for k, v in pairs:
            if not _is_real(v) or not math.isfinite(v):
                raise TerrainSpecError(f"parameter {k!r} must be a finite number, got {v!r}")
            converted.append((str(k), float(v)))
        object.__setattr__(self, "params", tuple(sorted(converted)))
        self._validate()
        object.__setattr__(self, "friction_map", _friction_map(self.friction_map, self.shape))

    def _validate(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in GENERATORS:
            raise TerrainSpecError(f"unknown terrain kind {self.kind!r}; choose one of {sorted(GENERATORS)}")
        for name in ("size_x", "size_y", "cell_size", "height_scale", "friction"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value):
                raise TerrainSpecError(f"{name} must be a finite number, got {value!r}")
        for name in ("size_x", "size_y", "cell_size", "height_scale"):
            value = getattr(self, name)
            if not value > 0:
                raise TerrainSpecError(f"{name} must be positive (metres), got {value!r}")
        if not MIN_FRICTION <= self.friction <= MAX_FRICTION:
            raise TerrainSpecError(f"friction must lie in [{MIN_FRICTION:g}, {MAX_FRICTION:g}], got {self.friction!r}")
        if not (math.isfinite(self.size_x / self.cell_size) and math.isfinite(self.size_y / self.cell_size)):
            raise TerrainSpecError(
                f"resolution not representable: size {self.size_x} x {self.size_y} m at {self.cell_size} m/cell"
            )
        if min(self.shape) < MIN_CELLS_PER_SIDE:
            raise TerrainSpecError(
                f"resolution too small: {self.shape[1]} x {self.shape[0]} cells "
                f"(size {self.size_x} x {self.size_y} m at {self.cell_size} m/cell); "
                f"need at least {MIN_CELLS_PER_SIDE} per side"
            )
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise TerrainSpecError(f"seed must be a non-negative integer, got {self.seed!r}")
        unknown = set(dict(self.params)) - set(GENERATORS[self.kind].defaults)
        if unknown:
            raise TerrainSpecError(
                f"unknown parameter(s) {sorted(unknown)} for kind {self.kind!r}; "
                f"known: {sorted(GENERATORS[self.kind].defaults)}"
            )
        problem = GENERATORS[self.kind].check(self.resolved_params())
        if problem:
            raise TerrainSpecError(f"kind {self.kind!r}: {problem}")

    @property
    def shape(self) -> tuple[int, int]:
        """Heightmap shape (rows along y, columns along x)."""
        return (round(self.size_y / self.cell_size) + 1, round(self.size_x / self.cell_size) + 1)

    def friction_grid(self) -> np.ndarray | None:
        """`friction_map` as a float64 (rows, cols) array, or None when the spec has none."""
        return np.array(self.friction_map, dtype=np.float64) if self.friction_map else None

    def resolved_params(self) -> dict[str, float]:
        """The generator's defaults overridden by `params`."""
        return {**GENERATORS[self.kind].defaults, **dict(self.params)}

    def replace(self, **changes: Any) -> TerrainSpec:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def geometry_key(self) -> str:
        """Hex digest of every field that shapes the heightmap (friction and friction map excluded): the cache
        key."""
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
        data["friction_map"] = [list(row) for row in self.friction_map]
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TerrainSpec:
        """Build a spec from `to_dict` output."""
        return cls(**data)


def _friction_map(values: Any, heightmap_shape: tuple[int, int]) -> FrictionMap:
    """`values` checked as a friction map (see TerrainSpec.friction_map) and stored as a tuple of row tuples."""
    if values is None or len(values) == 0:
        return ()
    try:
        raw = np.asarray(values)
    except ValueError:  # ragged rows
        raw = np.empty(0, dtype=object)
    if raw.dtype.kind not in "iuf":
        raise TerrainSpecError("friction_map must be a 2-D grid of numbers (rows of equal length)")
    grid = raw.astype(np.float64)
    if grid.ndim != 2 or grid.size == 0:
        raise TerrainSpecError(f"friction_map must be a non-empty 2-D grid, got shape {grid.shape}")
    if grid.shape[0] > heightmap_shape[0] or grid.shape[1] > heightmap_shape[1]:
        raise TerrainSpecError(
            f"friction_map of {grid.shape[0]} x {grid.shape[1]} cells is finer than the heightmap's "
            f"{heightmap_shape[0]} x {heightmap_shape[1]} samples"
        )
    if not np.isfinite(grid).all():
        raise TerrainSpecError("friction_map must hold finite numbers only")
    if not ((grid >= MIN_FRICTION) & (grid <= MAX_FRICTION)).all():
        raise TerrainSpecError(
            f"friction_map values must lie in [{MIN_FRICTION:g}, {MAX_FRICTION:g}], got "
            f"{grid.min():g} to {grid.max():g}"
        )
    return tuple(tuple(row) for row in grid.tolist())
