"""The held-out benchmark's protocol: its targets, source pairs, methods, seeds and the order units run in.

A unit is one (target, source seed, pipeline seed, method): one JSON file under
<out>/<target>/sources<k>/parts/seed<s>/<method>.json (the layout of an `adapt` run folder's parts), written
atomically when it ends, so a rerun continues where the last one stopped.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.adaptation.methods import fixed_name
from offroad_sim.constants import POLICIES_DIR


@dataclass(frozen=True)
class Target:
    """A held-out target of the benchmark: the rock field at one fixed friction or at its preset's draw."""

    name: str
    terrain: str
    """Terrain preset (geometry from its held-out seeds)."""
    friction: float | None
    """Fixed friction, or None for the preset's per-episode draw."""


FIXED_FRICTIONS = (0.45, 0.55, 0.60, 0.65, 0.70, 0.85)
"""The rock field's fixed target frictions: near grass (0.4), across the context and behaviour crossovers
(0.55-0.65) and near concrete (0.9)."""
TARGETS: dict[str, Target] = {
    t.name: t
    for t in [Target("rock-field", "rock", None)] + [Target(f"rock-{mu:.2f}", "rock", mu) for mu in FIXED_FRICTIONS]
}
"""rock-field: the paper's real-world field, friction U[0.57, 0.73] per episode; rock-<mu>: the same field at
friction mu."""

SourcePair = tuple[tuple[Path, Path], tuple[Path, Path]]
"""(model.zip, transition model) of the concrete and the grass source."""


def source_pair(concrete: Path, grass: Path, transition: str) -> SourcePair:
    """The two sources of folders `concrete` and `grass` with their transition model file `transition`."""
    return (concrete / "model.zip", concrete / transition), (grass / "model.zip", grass / transition)


SOURCE_SEEDS: dict[int, SourcePair] = {
    0: source_pair(POLICIES_DIR / "concrete", POLICIES_DIR / "grass", "transition_source_only.pt"),
    1: source_pair(POLICIES_DIR / "concrete-seed1", POLICIES_DIR / "grass-seed1", "transition.pt"),
}
"""Training seed -> its concrete and grass source, each with a transition model fit on its own terrain only."""
CEILING = POLICIES_DIR / "ceiling"
"""The trained-on-target ceiling: PPO with the sources' recipe and budget on the rock field's training pool."""

PIPELINE_SEEDS = tuple(range(15))
"""Pipeline seeds of every method but the sweep."""
SWEEP_SEEDS = tuple(range(10))
"""Pipeline seeds of the fixed-weight sweep."""
SWEEP_WEIGHTS = tuple(round(0.1 * k, 1) for k in range(11))
"""The sweep's fixed weights of the concrete source, 0, 0.1, ..., 1."""
COARSE_WEIGHTS = SWEEP_WEIGHTS[::2]
"""The sweep's coarse grid 0, 0.2, ..., 1, run before the rest."""
QUALITY = "CARoL quality"
"""CARoL with quality-aware weights (carol.quality_weights at QUALITY_ETA): Algorithm 1 like CARoL."""
QUALITY_ETA = 16.0
"""The quality-aware rule's eta, chosen on the training targets only (`python -m offroad_sim.online eta`,
benchmarks/results/online/eta.json)."""
CONTEXT_METHODS = ("CARoL", "CARoL+", QUALITY)
"""The methods that need the context weights."""

PROTOCOL = AdaptConfig(eval_episodes=100, lfs_multiplier=10, plus=True, fixed_weights=SWEEP_WEIGHTS)
"""Every target's settings apart from terrain and friction: the paper's budget (10 iterations x 8 episodes), a
fixed context budget (AdaptConfig's default), 100 evaluation episodes per method and seed (the same reset seeds
for every method)."""


def target_config(target: Target) -> AdaptConfig:
    """PROTOCOL on `target`."""
    return dataclasses.replace(PROTOCOL, target=target.terrain, friction=target.friction)


def unit_folder(out: Path, target: str, source_seed: int) -> Path:
    """Where the parts and models of `target` with the sources of `source_seed` live under benchmark folder `out`."""
    return out / target / f"sources{source_seed}"


Unit = tuple[str, int, int, str]
"""(target, source seed, pipeline seed, method)."""


def stage(targets, source_seeds, seeds, methods) -> list[Unit]:
    """Every unit of the product, target-major within each pipeline seed (seed k everywhere before seed k + 1)."""
    return [(t, k, s, m) for s in seeds for k in source_seeds for t in targets for m in methods]


def plan() -> list[Unit]:
    """Every unit of the benchmark, the most decisive first: CARoL, SK and PD on the rock field and at 0.60 with
    the seed-0 sources; CARoL quality there; then the other targets (with CARoL quality); the coarse sweep; the
    second source seed; the ceiling, CARoL+, LfS and the fine sweep; LfS x10 last (it costs as much as all the
    others together). Without duplicates."""
    core = ("CARoL", "SK concrete", "SK grass", "PD")
    first, rest = ["rock-field", "rock-0.60"], [t for t in TARGETS if t not in ("rock-field", "rock-0.60")]
    fine = [fixed_name(w) for w in SWEEP_WEIGHTS if w not in COARSE_WEIGHTS]
    stages = [
        stage(first, [0], PIPELINE_SEEDS, core),
        stage(first, [0], PIPELINE_SEEDS, (QUALITY,)),
        stage(rest, [0], PIPELINE_SEEDS, (*core, QUALITY)),
        stage(list(TARGETS), [0], SWEEP_SEEDS, [fixed_name(w) for w in COARSE_WEIGHTS]),
        stage(list(TARGETS), [1], PIPELINE_SEEDS, core),
        stage(list(TARGETS), [0], PIPELINE_SEEDS, ("ceiling", "CARoL+", "LfS")),
        stage(list(TARGETS), [0], SWEEP_SEEDS, fine),
        stage(list(TARGETS), [0], PIPELINE_SEEDS, (f"LfS x{PROTOCOL.lfs_multiplier}",)),
    ]
    return list(dict.fromkeys(u for units in stages for u in units))
