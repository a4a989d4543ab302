"""Optional on-disk heightmap cache keyed by a hash of the spec's geometry."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from terrains.generators import Heightmap, generate
from terrains.spec import TerrainSpec


class HeightmapCache:
    """Stores generated heightmaps as `<directory>/<kind>-<geometry_key>.npy`.

    Friction is not part of the key: it does not change the geometry. Writes are atomic (temp file and
    rename), so concurrent workers sharing a directory never read a half-written map.
    """

    def __init__(self, directory: str | os.PathLike[str]) -> None:
        self.directory = Path(directory)

    def path(self, spec: TerrainSpec) -> Path:
        """Where the heightmap of `spec` is (or would be) stored."""
        return self.directory / f"{spec.kind}-{spec.geometry_key()}.npy"

    def get(self, spec: TerrainSpec) -> Heightmap:
        """The cached heightmap of `spec`, generating and storing it on a miss."""
        path = self.path(spec)
        if path.exists():
            heights = np.load(path)
            if heights.shape == spec.shape and heights.dtype == np.float32:
                return heights
        heights = generate(spec)
        self.directory.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=self.directory, suffix=".tmp", delete=False) as tmp:
            np.save(tmp, heights)
        os.replace(tmp.name, path)
        return heights
