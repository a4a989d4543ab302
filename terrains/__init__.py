"""Procedural heightfield terrains (plain numpy; imports neither offroad_sim nor carol)."""

from terrains.cache import HeightmapCache
from terrains.generators import GENERATORS, generate
from terrains.presets import (
    CARD_PRESETS,
    FRICTION_PRIORS,
    HELDOUT_SEEDS,
    PRESETS,
    TRAINING_SEEDS,
    TerrainPreset,
    get_preset,
)
from terrains.spec import TerrainSpec, TerrainSpecError

__all__ = [
    "CARD_PRESETS",
    "FRICTION_PRIORS",
    "GENERATORS",
    "HELDOUT_SEEDS",
    "PRESETS",
    "TRAINING_SEEDS",
    "HeightmapCache",
    "TerrainPreset",
    "TerrainSpec",
    "TerrainSpecError",
    "generate",
    "get_preset",
]
