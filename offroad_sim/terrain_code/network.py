"""The SWAE network: its configuration, the fixed texture features and the torch model (encoder + decoder).

A PCA-initialised residual SWAE (docs/swae.md gives the reasoning behind every choice):

* Input: a (32, 32) footprint patch (`offroad_sim.footprint.FOOTPRINT`) of relative elevations in metres,
  divided by the fixed `input_scale` = 0.25 m, so inputs are O(1).
* PCA part (fit on the training patches, stored in the weights as frozen buffers): mean mu (1024), the 16
  leading components V (16 x 1024) and the standard deviation s_k of each coefficient.
* Encoder: z = tanh(a * V (x - mu) / s + r(x) + W_t t(x)). `a` is a trained per-dimension gain initialised to 0.851
  (tanh(0.851 u) ~ 2 Phi(u) - 1, so standard-normal PCA coefficients map to roughly uniform codes, the
  prior); r(x) is a small convolutional residual: conv 4x4 stride 4 (1 -> 16, 32x32 -> 8x8) ReLU, conv 2x2
  stride 2 (16 -> 32, 8x8 -> 4x4) ReLU, flatten (512), linear 512 -> 16 initialised to zero. The tanh
  output *is* the terrain code: no other layer sits between the trained encoder and the observation.
  t(x) are 4 fixed, parameter-free quadrant texture features (`texture_features`), W_t (16 x 4) is trained and
  initialised to zero.
* Decoder (training and evaluation only): x_hat = mu + V^T (s * atanh(clip(z)) / a) + h(z), h an MLP
  16 -> 256 -> 256 -> 1024 (ReLU) whose last layer is initialised to zero.
  At initialisation decode(encode(x)) is therefore exactly the PCA-16 reconstruction (up to the clip at
  |z| <= 1 - code_clip), so training starts from PCA's error and every improvement is measured from it.
* Prior: uniform on [-1, 1]^16.

Importing this module does not import torch: the torch model and its construction (`build_net`, `reconstruct`,
`net_from_state`) live in `torch_model`, so the compiled inference path (`offroad_sim.terrain_code.inference`)
can use `SWAEConfig` and the texture features.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from offroad_sim.footprint import FOOTPRINT
from offroad_sim.terrain_code.base import CODE_DIM
from offroad_sim.terrain_code.baselines import pca_fit

GAIN_INIT = 0.851
"""Initial per-dimension gain a: tanh(0.851 u) approximates 2 Phi(u) - 1 (max error ~0.01 on u ~ N(0, 1)),
so whitened PCA coefficients become roughly U[-1, 1] codes, the prior."""


@dataclass(frozen=True)
class SWAEConfig:
    """Architecture and input scaling of the SWAE (stored with the weights).

    Attributes:
        rows, cols: patch size (must match the footprint layout; divisible by 8).
        res_channels: output channels of the residual branch's two convolutions (4x4/4, then 2x2/2).
        decoder_hidden: width of the two hidden layers of the decoder's residual MLP h.
        roughness_blocks: the training-only roughness head predicts blocks x blocks roughness values.
        roughness_range: (low, high): the head's target saturates to this range (`roughness_target`), so the
            code need not carry how smooth the smoothest or how rough the roughest patches are; None: no limit.
        latent_dim: code length (the env needs CODE_DIM = 16); also the number of PCA components.
        input_scale: metres of relative elevation that map to 1.0 at the network input.
        code_clip: the decoder inverts tanh on clip(z, -1 + code_clip, 1 - code_clip).
        texture_features: feed the 4 fixed quadrant texture features (`texture_features`) to the residual
            branch through their own zero-initialised linear layer.
        prior: latent prior; only "uniform" (U[-1, 1]^latent_dim) is implemented.
    """

    rows: int = FOOTPRINT.rows
    cols: int = FOOTPRINT.cols
    res_channels: tuple[int, int] = (16, 32)
    decoder_hidden: int = 256
    roughness_blocks: int = 2
    roughness_range: tuple[float, float] | None = None
    latent_dim: int = CODE_DIM
    input_scale: float = 0.25
    code_clip: float = 1e-6
    texture_features: bool = True
    prior: str = "uniform"

    def __post_init__(self) -> None:
        object.__setattr__(self, "res_channels", tuple(int(c) for c in self.res_channels))
        if self.roughness_range is not None:
            low, high = (float(v) for v in self.roughness_range)
            if not low < high:
                raise ValueError(f"roughness_range must be (low, high) with low < high, got {self.roughness_range}")
            object.__setattr__(self, "roughness_range", (low, high))
        if self.rows % 8 or self.cols % 8 or self.rows < 8 or self.cols < 8:
            raise ValueError(f"patch {self.rows} x {self.cols} must be a positive multiple of 8 on each side")
        if len(self.res_channels) != 2 or min(self.res_channels) < 1:
            raise ValueError(f"res_channels must be two positive ints, got {self.res_channels}")
        if self.prior != "uniform":
            raise ValueError(f"unknown prior {self.prior!r}; only 'uniform' (U[-1,1]^d) is implemented")
        if not self.input_scale > 0 or self.latent_dim < 1 or self.decoder_hidden < 1:
            raise ValueError("input_scale, latent_dim and decoder_hidden must be positive")
        if not 0 < self.code_clip < 0.5:
            raise ValueError(f"code_clip must lie in (0, 0.5), got {self.code_clip}")
        if self.latent_dim > self.rows * self.cols:
            raise ValueError("latent_dim cannot exceed the number of patch samples (PCA components)")

    @property
    def pixels(self) -> int:
        return self.rows * self.cols

    @property
    def residual_features(self) -> int:
        """Inputs of the residual branch's linear layer: c2 x (rows / 8) x (cols / 8)."""
        return self.res_channels[1] * (self.rows // 8) * (self.cols // 8)

    def to_dict(self) -> dict[str, Any]:
        out = {**dataclasses.asdict(self), "res_channels": list(self.res_channels)}
        if self.roughness_range is not None:
            out["roughness_range"] = list(self.roughness_range)
        return out


TEXTURE_EPS = 1e-6
"""Added to the mean squared de-planed residual (input_scale units) before the log in `texture_features`."""


@functools.cache
def _deplane_projector() -> np.ndarray:
    """(16, 16) float64 projector removing the best-fit plane a + b i + c j from a 4 x 4 block (row-major)."""
    i, j = np.meshgrid(np.arange(4.0), np.arange(4.0), indexing="ij")
    basis = np.stack([np.ones(16), i.ravel() - 1.5, j.ravel() - 1.5], axis=1)
    return np.eye(16) - basis @ np.linalg.pinv(basis)


def texture_features(patches: np.ndarray, input_scale: float = 0.25) -> np.ndarray:
    """Fixed texture features of (N, rows, cols) patches in metres: (N, 4) float32.

    Each 4 x 4 block of the patch (the residual branch's first convolution sees the same blocks) minus its
    best-fit plane; the mean square of these residuals (input_scale units) over each quadrant (2 x 2,
    forward-major) gives f = 0.25 ln(ms + TEXTURE_EPS) + 2: about -1.5 on smooth concrete, +0.5 on grass
    bumps, higher on rocks. Parameter-free; the compiled encoder computes it from its blocks directly.
    """
    x = np.asarray(patches, dtype=np.float32)
    n, rows, cols = x.shape
    blocks = x.reshape(n, rows // 4, 4, cols // 4, 4).transpose(0, 1, 3, 2, 4).reshape(-1, 16)
    return _texture_from_blocks(blocks, n, rows, cols, np.float32(1.0 / input_scale**2), deplane_projector_f32())


@functools.cache
def deplane_projector_f32() -> np.ndarray:
    """`_deplane_projector` as contiguous float32 (the numpy texture features and encoder use it)."""
    return np.ascontiguousarray(_deplane_projector(), dtype=np.float32)


def _texture_from_blocks(
    blocks: np.ndarray, n: int, rows: int, cols: int, inv_scale2: np.float32, projector: np.ndarray
) -> np.ndarray:
    r = blocks @ projector
    r *= r
    ms = r.reshape(n, 2, rows // 8, 2, (cols // 8) * 16).sum(axis=(2, 4)).reshape(n, 4)
    ms *= inv_scale2 / np.float32(rows * cols / 4)
    ms += np.float32(TEXTURE_EPS)
    out = np.log(ms, out=ms)
    out *= np.float32(0.25)
    out += np.float32(2.0)
    return out


def pca_coefficient_fit(scaled_patches: np.ndarray, n_components: int) -> tuple[np.ndarray, ...]:
    """(mean, components, coefficient std) of PCA on (N, rows, cols) scaled patches (float64 fit)."""
    mean, comp = pca_fit(scaled_patches, n_components)
    coeff = (scaled_patches.reshape(len(scaled_patches), -1).astype(np.float64) - mean) @ comp.T
    return mean, comp, np.maximum(coeff.std(axis=0), 1e-6)
