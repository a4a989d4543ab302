"""Compiled inference of the trained SWAE encoder (the env's terrain code); importing it never imports torch.

`SWAEEncoder` re-implements the encoder of `offroad_sim.terrain_code.network` as one numba kernel per batch
(float32, scale/gain/mean folded into the weights, its buffers allocated once per call); it matches the torch encoder to
~1e-5 and costs about 8-11 us per patch. `load_shipped_encoder` loads policies/swae/swae.npz.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numba
import numpy as np

from offroad_sim.footprint import FOOTPRINT, FootprintLayout
from offroad_sim.terrain_code.network import TEXTURE_EPS, SWAEConfig, deplane_projector_f32
from offroad_sim.terrain_code.weights import SHIPPED_WEIGHTS, encoder_fingerprint, load_weights


@numba.njit(nogil=True, cache=True)
def _encode(x: np.ndarray, rows: int, cols: int, w1: np.ndarray, b1: np.ndarray, w2: np.ndarray, b2: np.ndarray,
            projector: np.ndarray, quadrant: np.ndarray, texture_scale: np.float32, w_all: np.ndarray,
            out: np.ndarray) -> None:  # fmt: skip
    """out[n] = tanh(features(x[n]) @ w_all), x (N, rows * cols) row-major patches; see `SWAEEncoder`."""
    c1, c2 = w1.shape[1], w2.shape[1]
    rows4, cols4, rows8, cols8 = rows // 4, cols // 4, rows // 8, cols // 8
    texture = projector.shape[0] > 0
    zero = np.float32(0.0)
    blocks = np.empty((rows4 * cols4, 16), dtype=np.float32)
    h1 = np.empty((rows4 * cols4, c1), dtype=np.float32)
    taps = np.empty((rows8 * cols8, 4 * c1), dtype=np.float32)
    h2 = np.empty((rows8 * cols8, c2), dtype=np.float32)
    deplaned = np.empty((rows4 * cols4, projector.shape[1]), dtype=np.float32)
    features = np.empty(w_all.shape[0], dtype=np.float32)
    features[-1] = 1.0  # the bias row
    code = np.empty(w_all.shape[1], dtype=np.float32)
    pixels, conv_end = rows * cols, rows * cols + rows8 * cols8 * c2
    for n in range(x.shape[0]):
        patch = x[n]
        features[:pixels] = patch  # PCA part: the patch itself
        for br in range(rows4):  # 4 x 4 blocks, one row of 16 taps each
            for bc in range(cols4):
                for kh in range(4):
                    for kw in range(4):
                        blocks[br * cols4 + bc, kh * 4 + kw] = patch[(4 * br + kh) * cols + 4 * bc + kw]
        np.dot(blocks, w1, h1)  # conv 4x4 stride 4, then bias and ReLU in place
        for i in range(h1.shape[0]):
            for j in range(c1):
                h1[i, j] = np.maximum(h1[i, j] + b1[j], zero)
        for r2 in range(rows8):  # conv 2x2 stride 2 on the channels-last (rows/4, cols/4, c1) map
            for c2i in range(cols8):
                for kh in range(2):
                    for kw in range(2):
                        for c in range(c1):
                            taps[r2 * cols8 + c2i, (kh * 2 + kw) * c1 + c] = h1[(2 * r2 + kh) * cols4 + 2 * c2i + kw, c]
        np.dot(taps, w2, h2)
        for i in range(h2.shape[0]):  # bias and ReLU, written row-major into the features
            for j in range(c2):
                features[pixels + i * c2 + j] = np.maximum(h2[i, j] + b2[j], zero)
        if texture:  # de-planed blocks squared, summed per quadrant; ln(ms + eps) = log1p(ms / eps) + ln(eps)
            np.dot(blocks, projector, deplaned)
            features[conv_end : conv_end + 4] = 0.0
            for b in range(deplaned.shape[0]):
                squares = zero  # np.sum(deplaned[b] ** 2), without a temporary array
                for t in range(deplaned.shape[1]):
                    squares += deplaned[b, t] * deplaned[b, t]
                features[conv_end + quadrant[b]] += squares
            for q in range(4):
                features[conv_end + q] = np.log1p(features[conv_end + q] * texture_scale)
        np.dot(features, w_all, code)
        for j in range(code.shape[0]):
            out[n, j] = np.tanh(code[j])


class SWAEEncoder:
    """The trained SWAE encoder as a `TerrainEncoder`: numpy arrays and a numba kernel, deterministic,
    picklable.

    `encode(patches)` maps (N, rows, cols) float32 relative elevations (metres) to (N, 16) float32 codes in
    [-1, 1] (tanh output; the training prior is U[-1, 1]^16). Batched: one call encodes all N patches.

    The input scale, PCA mean, components, coefficient std and gain are folded at load time into one
    (features, d) matrix whose last row is the bias, and the input scale into the first convolution. The
    kernel (`_encode`) then runs per patch: the PCA part, the two stride == kernel convolutions with ReLU,
    the texture features, one tanh; float32 throughout (7.8-11 us for one patch, 9 us per patch in a batch of
    6,000, on the 2-core development machine, whose speed varies by that much).

    Args:
        config: the architecture the weights belong to.
        state: the state dict (float32 arrays, torch names and layouts) from `load_weights`.
        layout: the footprint layout (must match config rows x cols).
        source: where the weights came from (for messages and repr).
    """

    def __init__(
        self,
        config: SWAEConfig,
        state: dict[str, np.ndarray],
        layout: FootprintLayout = FOOTPRINT,
        source: str = "<memory>",
    ) -> None:
        if (layout.rows, layout.cols) != (config.rows, config.cols):
            raise ValueError(
                f"weights are for {config.rows} x {config.cols} patches, layout is {layout.rows} x {layout.cols}"
            )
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
        b_pca = -(f64(state["pca_mean"]) @ comp.T) * g
        # conv 4x4/4: torch (c1, 1, 4, 4) -> (16 [kh, kw], c1), input scale folded in.
        self._w1 = f32(f64(state["res_conv.0.weight"]).reshape(c1, 16).T * inv_scale)
        self._b1 = f32(state["res_conv.0.bias"])
        # conv 2x2/2: torch (c2, c1, 2, 2) -> (4 * c1 [kh, kw, c_in], c2).
        self._w2 = f32(state["res_conv.2.weight"].transpose(2, 3, 1, 0).reshape(4 * c1, c2))
        self._b2 = f32(state["res_conv.2.bias"])
        # Linear: torch flattens the (c2, H, W) map; the kernel holds (H, W, c2).
        h3, w3 = config.rows // 8, config.cols // 8
        fc = state["res_fc.weight"].reshape(d, c2, h3, w3).transpose(0, 2, 3, 1).reshape(d, -1)
        bias = b_pca + f64(state["res_fc.bias"])
        blocks_w = [f32(comp.T * g * inv_scale), f32(fc.T)]
        self._projector = np.zeros((0, 16), dtype=np.float32)
        self._quadrant = np.zeros(0, dtype=np.int64)
        self._texture_scale = np.float32(0.0)
        if config.texture_features:
            # texture = 0.25 ln(ms + eps) + 2, ms = squared de-planed blocks summed per quadrant / count:
            # the kernel sums the quadrants (times 1 / (count * scale^2 * eps)), the affine map folds into
            # the linear layer (0.25 W) and the bias (2 W 1 + 0.25 ln(eps) W 1).
            w_tex = f64(state["res_texture.weight"]).T
            blocks_w.append(f32(0.25 * w_tex))
            bias = bias + (2.0 + 0.25 * np.log(TEXTURE_EPS)) * w_tex.sum(axis=0)
            br, bc = np.meshgrid(
                np.arange(rows_b := config.rows // 4), np.arange(cols_b := config.cols // 4), indexing="ij"
            )
            self._quadrant = ((br // (rows_b // 2)) * 2 + bc // (cols_b // 2)).ravel().astype(np.int64)
            self._texture_scale = np.float32(inv_scale**2 / (config.pixels / 4) / TEXTURE_EPS)
            self._projector = deplane_projector_f32()
        # One (features, d) matrix: PCA rows, residual linear rows, texture rows, then the bias as the last row.
        self._w_all = f32(np.concatenate([*blocks_w, f32(bias)[None]], axis=0))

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
        out = np.empty((len(x), self._w_all.shape[1]), dtype=np.float32)
        self.encode_into(np.ascontiguousarray(x).reshape(len(x), -1), out)
        return out

    def encode_into(self, patches: np.ndarray, out: np.ndarray) -> None:
        """`encode` without checks or allocations: patches (N, rows * cols) float32 row-major, out (N, 16)
        float32 (the env's every step)."""
        _encode(patches, self.config.rows, self.config.cols, self._w1, self._b1, self._w2, self._b2,
                self._projector, self._quadrant, self._texture_scale, self._w_all, out)  # fmt: skip

    def __repr__(self) -> str:
        return f"SWAEEncoder(source={self.source!r}, res_channels={self.config.res_channels})"


def load_shipped_encoder(layout: FootprintLayout = FOOTPRINT) -> SWAEEncoder:
    """The shipped, trained encoder (`policies/swae/swae.npz`); no network access, no training."""
    return SWAEEncoder.from_file(SHIPPED_WEIGHTS, layout)
