"""Footprint datasets for the terrain encoder: patches at random poses on many seeded terrains.

A dataset is a set of (N, rows, cols) float32 footprint patches (relative elevations in metres, exactly what
`OffroadNavEnv` feeds its encoder, see `offroad_sim.footprint`) with the terrain kind and geometry seed of
each. Every terrain kind in `terrains.GENERATORS` contributes the same number of seeds and poses.

Seeds: the encoder only ever sees `terrains.TRAINING_SEEDS`. Inside that range the training split uses seeds
`TRAIN_SEED_START + i` and the encoder's own held-out split (validation, PCA comparison, kind classification)
uses `VALIDATION_SEED_START + i`, so no terrain geometry is shared between the two splits and none comes from
`terrains.HELDOUT_SEEDS` (reserved for policy evaluation).

Poses: positions are uniform on the map shrunk by `margin` metres on every side (the footprint reaches
at most ~2.8 m from the car, so with the default 3 m margin no sample falls off the map), headings uniform in
[-pi, pi). The pose generator is seeded from (pose_seed, kind, terrain seed), so a dataset is a pure function
of its arguments.

`get_dataset` builds one split or reads it from the cache folder (`DEFAULT_CACHE`, runs/swae_data/), keyed
by `generator_fingerprint()`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tempfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offroad_sim.constants import REPO_DIR
from offroad_sim.footprint import FOOTPRINT, FootprintLayout, HeightmapSampler
from terrains import GENERATORS, TRAINING_SEEDS, TerrainSpec, generate

TRAIN_SEED_START = 0
"""First geometry seed of the encoder's training split (inside TRAINING_SEEDS)."""

VALIDATION_SEED_START = 500_000
"""First geometry seed of the encoder's held-out split (inside TRAINING_SEEDS, disjoint from training)."""

DEFAULT_CACHE = REPO_DIR / "runs" / "swae_data"
"""Default folder of the dataset cache (`get_dataset`)."""

KINDS: tuple[str, ...] = tuple(sorted(GENERATORS))
"""Terrain kinds in a dataset, in label order (label i is KINDS[i])."""


@dataclass(frozen=True)
class FootprintDataset:
    """Patches with their provenance.

    Attributes:
        patches: (N, rows, cols) float32 relative elevations, metres.
        labels: (N,) int64 index into `kinds`.
        seeds: (N,) int64 geometry seed of the terrain each patch comes from.
        kinds: kind name of each label.
    """

    patches: np.ndarray
    labels: np.ndarray
    seeds: np.ndarray
    kinds: tuple[str, ...] = KINDS

    def __len__(self) -> int:
        return len(self.patches)

    def save(self, path: str) -> None:
        """Write the dataset as a compressed .npz."""
        np.savez_compressed(
            path, patches=self.patches, labels=self.labels, seeds=self.seeds, kinds=np.array(self.kinds)
        )

    @classmethod
    def load(cls, path: str) -> FootprintDataset:
        """Read a dataset written by `save`."""
        with np.load(path) as f:
            return cls(f["patches"], f["labels"], f["seeds"], tuple(str(k) for k in f["kinds"]))


def generator_fingerprint(kinds: tuple[str, ...] = KINDS, layout: FootprintLayout = FOOTPRINT) -> str:
    """Short hex digest of everything that shapes a dataset besides seeds and poses: each kind's generator
    parameters (`TerrainSpec(kind).geometry_key()` at seed 0 covers map size, cell size, height_scale and the
    resolved defaults) and the footprint layout. Part of the dataset cache key, so a change of the terrain
    generator (e.g. hill_std 0.15 -> 0.2) never reuses stale cached patches."""
    fields = {
        "specs": {k: TerrainSpec(kind=k, seed=0).geometry_key() for k in kinds},
        "layout": dataclasses.asdict(layout),
    }
    return hashlib.sha256(json.dumps(fields, sort_keys=True, default=str).encode()).hexdigest()[:12]


def split_seeds(split: str, n_seeds: int) -> range:
    """The geometry seeds of split "train" or "validation" with `n_seeds` seeds per kind."""
    start = {"train": TRAIN_SEED_START, "validation": VALIDATION_SEED_START}.get(split)
    if start is None:
        raise ValueError(f"unknown split {split!r}; choose 'train' or 'validation'")
    seeds = range(start, start + n_seeds)
    if n_seeds < 1 or seeds.stop > TRAINING_SEEDS.stop or (split == "train" and seeds.stop > VALIDATION_SEED_START):
        raise ValueError(f"{n_seeds} {split} seeds from {start} leave the encoder's share of TRAINING_SEEDS")
    return seeds


def sample_poses(spec: TerrainSpec, n: int, pose_seed: int, margin: float = 3.0) -> tuple[np.ndarray, ...]:
    """(x, y, heading) arrays of `n` random poses on `spec`'s map (see module docstring)."""
    rng = np.random.default_rng([pose_seed, zlib.crc32(spec.kind.encode()), spec.seed])
    hx, hy = spec.size_x / 2 - margin, spec.size_y / 2 - margin
    if hx <= 0 or hy <= 0:
        raise ValueError(f"map {spec.size_x} x {spec.size_y} m is too small for a {margin} m margin")
    return rng.uniform(-hx, hx, n), rng.uniform(-hy, hy, n), rng.uniform(-np.pi, np.pi, n)


def build_dataset(
    seeds: range,
    poses_per_terrain: int,
    pose_seed: int = 0,
    kinds: tuple[str, ...] = KINDS,
    layout: FootprintLayout = FOOTPRINT,
    progress: bool = False,
) -> FootprintDataset:
    """Footprints at `poses_per_terrain` random poses on every (kind, seed) terrain, default map size.

    Seeds must lie in TRAINING_SEEDS (ValueError otherwise): the encoder never sees held-out geometry.
    """
    if seeds.start < TRAINING_SEEDS.start or seeds.stop > TRAINING_SEEDS.stop:
        raise ValueError(f"encoder seeds {seeds} must lie inside TRAINING_SEEDS {TRAINING_SEEDS}")
    jobs = [(k, s) for k in kinds for s in seeds]
    iterator = jobs
    if progress:
        from tqdm import tqdm

        iterator = tqdm(jobs, desc=f"terrains {seeds.start}..{seeds.stop - 1}", unit="map", leave=False)
    patches = np.empty((len(jobs) * poses_per_terrain, layout.rows, layout.cols), dtype=np.float32)
    labels = np.empty(len(patches), dtype=np.int64)
    seed_of = np.empty(len(patches), dtype=np.int64)
    for i, (kind, seed) in enumerate(iterator):
        spec = TerrainSpec(kind=kind, seed=seed)
        sampler = HeightmapSampler(generate(spec), spec.cell_size)
        x, y, heading = sample_poses(spec, poses_per_terrain, pose_seed)
        block = slice(i * poses_per_terrain, (i + 1) * poses_per_terrain)
        patches[block] = sampler.footprints(x, y, heading, layout)
        labels[block] = kinds.index(kind)
        seed_of[block] = seed
    return FootprintDataset(patches, labels, seed_of, tuple(kinds))


def get_dataset(split: str, n_seeds: int, poses: int, cache: str, progress: bool) -> FootprintDataset:
    """Build (or read from the cache) the dataset of one split. Pose seed 0 for train, 1 for validation.

    The cache file name includes `generator_fingerprint()` (terrain generator parameters + footprint layout),
    so entries built with other generator settings are never reused."""
    pose_seed = 0 if split == "train" else 1
    seeds = split_seeds(split, n_seeds)
    name = f"{split}-s{seeds.start}-n{n_seeds}-p{poses}-ps{pose_seed}-g{generator_fingerprint()}.npz"
    path = Path(cache) / name if cache else None
    if path is not None and path.is_file():
        try:
            return FootprintDataset.load(str(path))
        except Exception:  # noqa: BLE001 - a broken cache entry is rebuilt
            pass
    data = build_dataset(seeds, poses, pose_seed=pose_seed, progress=progress)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npz", delete=False) as tmp:
            np.savez(tmp, patches=data.patches, labels=data.labels, seeds=data.seeds, kinds=np.array(data.kinds))
        os.replace(tmp.name, path)
    return data
