"""The terrain-encoder interface: footprint patch -> 16-d terrain code in [-1, 1] (obs[0:16]).

`TerrainEncoder` is the protocol every encoder implements; the env's default is the trained SWAE
(`offroad_sim.terrain_code.inference.SWAEEncoder`, shipped in policies/swae/). `BlockStatsEncoder` is the
fixed, parameter-free reduction the SWAE replaced, kept as a baseline (benchmarks/swae_eval.py measures env
throughput with both).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from offroad_sim.footprint import FOOTPRINT, FootprintLayout

CODE_DIM = 16
"""Length of the terrain code in the observation."""


@runtime_checkable
class TerrainEncoder(Protocol):
    """Maps footprint patches to terrain codes.

    `encode` takes (N, rows, cols) float32 relative elevations in metres (see offroad_sim.footprint) and
    returns (N, CODE_DIM) float32 codes in [-1, 1]. It must be deterministic and picklable. An encoder may
    also offer `encode_into(patches, out)`, the same codes written into `out` from (N, rows * cols) patches
    without allocating (`encode_into` below falls back to `encode`).
    """

    layout: FootprintLayout

    def encode(self, patches: np.ndarray) -> np.ndarray: ...


class BlockStatsEncoder:
    """Mean and spread of elevation over a 4 x 2 grid of footprint blocks.

    The patch is cut into 4 blocks along the forward axis (far to near) by 2 across (left, right). Code
    entries 0-7 are tanh(mean elevation / 0.25 m) of each block, entries 8-15 are
    2 * tanh(std of elevation / 0.05 m) - 1, in the same block order. Both lie in [-1, 1]: the first
    half says whether the ground ahead rises or falls, the second how rough it is.
    """

    MEAN_SCALE = 0.25
    """Elevation (metres) at which the mean entries reach tanh(1) = 0.76."""
    STD_SCALE = 0.05
    """Roughness (metres) at which the spread entries reach 2 tanh(1) - 1 = 0.52."""

    def __init__(self, layout: FootprintLayout = FOOTPRINT) -> None:
        if layout.rows % 4 or layout.cols % 2:
            raise ValueError(f"footprint {layout.rows} x {layout.cols} does not split into 4 x 2 blocks")
        self.layout = layout
        # Averaging matrix (rows*cols, 8): column k averages block k (forward-major, then left/right).
        forward_block = np.arange(layout.rows)[:, None] * 4 // layout.rows
        block = forward_block * 2 + np.arange(layout.cols)[None] * 2 // layout.cols
        self._average = (np.eye(8)[block.ravel()] / (layout.rows * layout.cols / 8)).astype(np.float64)

    def encode(self, patches: np.ndarray) -> np.ndarray:
        """(N, rows, cols) patches -> (N, 16) float32 codes in [-1, 1]."""
        flat = np.asarray(patches, dtype=np.float64).reshape(len(patches), -1)
        mean = flat @ self._average
        std = np.sqrt(np.maximum((flat * flat) @ self._average - mean * mean, 0.0))
        code = np.concatenate([np.tanh(mean / self.MEAN_SCALE), 2 * np.tanh(std / self.STD_SCALE) - 1], axis=1)
        return code.astype(np.float32)


def encode_into(encoder: TerrainEncoder, patches: np.ndarray, out: np.ndarray) -> None:
    """Write `encoder`'s codes of (N, rows * cols) float32 `patches` into `out` (N, CODE_DIM): the encoder's
    own `encode_into` where it has one, else its `encode`."""
    fast = getattr(encoder, "encode_into", None)
    if fast is not None:
        fast(patches, out)
    else:
        out[...] = encoder.encode(patches.reshape(len(patches), encoder.layout.rows, encoder.layout.cols))
