"""Numpy inference of the trained SWAE encoder (the env's terrain code); importing it never imports torch.

`SWAEEncoder` re-implements the encoder of `offroad_sim.terrain_code.network` (stride == kernel convolutions as
reshape/transpose + one matmul each, float32, scale/gain/mean folded into the weights); it matches the torch
encoder to ~1e-5 and costs a few tens of microseconds per patch. `load_shipped_encoder` loads
policies/swae/swae.npz.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from offroad_sim.footprint import FOOTPRINT, FootprintLayout
from offroad_sim.terrain_code.network import TEXTURE_EPS, SWAEConfig, deplane_projector_f32
from offroad_sim.terrain_code.weights import SHIPPED_WEIGHTS, encoder_fingerprint, load_weights


class SWAEEncoder:
    """The trained SWAE encoder as a `TerrainEncoder`: numpy only, deterministic, picklable.

    `encode(patches)` maps (N, rows, cols) float32 relative elevations (metres) to (N, 16) float32 codes in
    [-1, 1] (tanh output; the training prior is U[-1, 1]^16). Batched: one call encodes all N patches.

    The input scale, PCA mean, components, coefficient std and gain are folded into one (pixels, d) matrix
    and a bias at load time, and the input scale into the first convolution, so an encode is: one matmul
    (PCA part), two stride == kernel convolutions as reshape/transpose + matmul + ReLU, one matmul, tanh;
    about 15 numpy calls (~50 us for one patch on the development machine, 2 shared cores).

    Args:
        config: the architecture the weights belong to.
        state: the state dict (float32 arrays, torch names and layouts) from `load_weights`.
        layout: the footprint layout (must match config rows x cols).
        source: where the weights came from (for messages and repr).
    """

    def __init__(self, config: SWAEConfig, state: dict[str, np.ndarray], layout: FootprintLayout = FOOTPRINT,
                 source: str = "<memory>") -> None:
        if (layout.rows, layout.cols) != (config.rows, config.cols):
            raise ValueError(f"weights are for {config.rows} x {config.cols} patches, layout is "
                             f"{layout.rows} x {layout.cols}")
        self.config, self.layout, self.source = config, layout, source
        self.fingerprint = encoder_fingerprint(state)
        f32 = functools.partial(np.ascontiguousarray, dtype=np.float32)
        f64 = functools.partial(np.asarray, dtype=np.float64)
        inv_scale = 1.0 / config.input_scale
        d = config.latent_dim
        c1, c2 = config.res_channels
        # PCA part: a * V (x / scale - mu) / s = x @ w_pca + b_pca (folded in float64, stored float32).
        g = f64(state["gain"]) / f64(state["pca_std"])
        comp = f64(state["pca_components"])
        self._w_pca = f32(comp.T * g * inv_scale)
        b_pca = -(f64(state["pca_mean"]) @ comp.T) * g
        # conv 4x4/4: torch (c1, 1, 4, 4) -> (16 [kh, kw], c1), input scale folded in.
        self._w1 = f32(f64(state["res_conv.0.weight"]).reshape(c1, 16).T * inv_scale)
        self._b1 = f32(state["res_conv.0.bias"])
        # conv 2x2/2: torch (c2, c1, 2, 2) -> (4 * c1 [kh, kw, c_in], c2).
        self._w2 = f32(state["res_conv.2.weight"].transpose(2, 3, 1, 0).reshape(4 * c1, c2))
        self._b2 = f32(state["res_conv.2.bias"])
        # Linear: torch flattens the (c2, H, W) map; the numpy path holds (H, W, c2).
        h3, w3 = config.rows // 8, config.cols // 8
        fc = state["res_fc.weight"].reshape(d, c2, h3, w3).transpose(0, 2, 3, 1).reshape(d, -1)
        self._w_fc = f32(fc.T)
        self._bias = f32(b_pca + f64(state["res_fc.bias"]))
        self._w_tex = self._agg = None
        if config.texture_features:
            # texture = 0.25 ln(ms + eps) + 2, ms = squared de-planed blocks summed per quadrant / count:
            # the quadrant sums (with 1 / (count * scale^2)) are one matmul, the affine map folds into the
            # linear layer (0.25 W) and the bias (2 W 1).
            w_tex = f64(state["res_texture.weight"]).T
            self._w_tex = f32(0.25 * w_tex)
            self._bias = f32(f64(self._bias) + (2.0 + 0.25 * np.log(TEXTURE_EPS)) * w_tex.sum(axis=0))
            br, bc = np.meshgrid(np.arange(rows_b := config.rows // 4), np.arange(cols_b := config.cols // 4),
                                 indexing="ij")
            quadrant = ((br // (rows_b // 2)) * 2 + bc // (cols_b // 2)).ravel()
            agg = np.repeat(np.eye(4)[quadrant], 16, axis=0) * inv_scale ** 2 / (config.pixels / 4) / TEXTURE_EPS
            self._agg = f32(agg)
            self._projector = deplane_projector_f32()
        self._zero = np.float32(0.0)
        self._ones1 = np.ones((1, 1), dtype=np.float32)
        blocks_w = [self._w_pca, self._w_fc] + ([self._w_tex] if self._w_tex is not None else []) + [self._bias[None]]
        self._w_all = f32(np.concatenate(blocks_w, axis=0))

    @classmethod
    def from_file(cls, path: str | Path, layout: FootprintLayout = FOOTPRINT) -> SWAEEncoder:
        """Load the encoder part of a weights file (SWAEWeightsError naming the file on failure)."""
        config, state, _ = load_weights(path)
        return cls(config, state, layout, source=str(path))

    def encode(self, patches: np.ndarray) -> np.ndarray:
        """(N, rows, cols) patches in metres -> (N, 16) float32 codes in [-1, 1]."""
        x = np.asarray(patches, dtype=np.float32)
        rows, cols = self.config.rows, self.config.cols
        if x.ndim != 3 or x.shape[1:] != (rows, cols):
            raise ValueError(f"expected (N, {rows}, {cols}) patches, got {x.shape}")
        n = len(x)
        zero = self._zero
        # 4 x 4 blocks: (N, R/4, 4, C/4, 4) -> (N, R/4, C/4, 4, 4) -> rows of 16 taps, one row per block.
        blocks = x.reshape(n, rows // 4, 4, cols // 4, 4).transpose(0, 1, 3, 2, 4).reshape(-1, 16)
        # conv 4x4 stride 4 (input scale folded into the weights), ReLU.
        h = blocks @ self._w1
        h += self._b1
        np.maximum(h, zero, out=h)
        # conv 2x2 stride 2 on the channels-last (N, R/4, C/4, c1) map, ReLU.
        c1 = h.shape[1]
        h = h.reshape(n, rows // 8, 2, cols // 8, 2, c1).transpose(0, 1, 3, 2, 4, 5).reshape(-1, 4 * c1) @ self._w2
        h += self._b2
        np.maximum(h, zero, out=h)
        ones = self._ones1 if n == 1 else np.ones((n, 1), dtype=np.float32)  # the bias is _w_all's last row
        if self._agg is not None:
            # Texture: de-planed blocks, squared, summed per quadrant (/ count / scale^2 / eps, in _agg);
            # ln(ms + eps) = log1p(ms / eps) + ln(eps), the constant and the affine map are in _w_all.
            r = blocks @ self._projector
            r *= r
            ms = r.reshape(n, -1) @ self._agg
            np.log1p(ms, out=ms)
            features = (x.reshape(n, -1), h.reshape(n, -1), ms, ones)
        else:
            features = (x.reshape(n, -1), h.reshape(n, -1), ones)
        # PCA part, residual linear layer, texture layer and bias: one matmul on the concatenated features.
        z = np.concatenate(features, axis=1) @ self._w_all
        return np.tanh(z, out=z)

    def __repr__(self) -> str:
        return f"SWAEEncoder(source={self.source!r}, res_channels={self.config.res_channels})"


def load_shipped_encoder(layout: FootprintLayout = FOOTPRINT) -> SWAEEncoder:
    """The shipped, trained encoder (`policies/swae/swae.npz`); no network access, no training."""
    return SWAEEncoder.from_file(SHIPPED_WEIGHTS, layout)
