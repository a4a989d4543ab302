"""Sliced-Wasserstein Autoencoder (Kolouri et al. 2018) terrain encoder: footprint patch -> 16-d code.

The model (see docs/swae.md for the reasoning behind every choice):

* Input: a (32, 32) footprint patch (`offroad_sim.footprint.FOOTPRINT`) of relative elevations in metres,
  divided by the fixed `INPUT_SCALE` = 0.25 m (patches span roughly -0.5..+0.5 m, so inputs are O(1)).
* Encoder: three 4x4 stride-2 convolutions (1 -> 8 -> 16 -> 32 channels, padding 1, ReLU; 32 -> 16 -> 8 -> 4
  pixels), flatten (512), one linear layer to 16, then tanh. The tanh output *is* the terrain code: no
  other layer sits between the trained encoder and the observation.
* Prior: uniform on [-1, 1]^16. The SW term pulls the distribution of codes toward it, so codes fill the
  env's [-1, 1] range evenly, and tanh guarantees the range for any input.
* Decoder (training and evaluation only): linear 16 -> 256 -> 512 (ReLU), reshape 32 x 4 x 4, three 4x4
  stride-2 transposed convolutions (32 -> 32 -> 16 -> 8, ReLU) and a 3x3 convolution to one channel.
* Loss: mean squared reconstruction error (+ `l1_weight` x mean absolute error), in `INPUT_SCALE` units,
  plus `lam` x SW_2^2(codes, prior samples) over `n_projections` random unit directions, each 1-D problem
  solved exactly by sorting both projected sets.

Inference in the env uses `SWAEEncoder`, a pure-numpy re-implementation of the encoder (im2col convolutions
on float32 weights) that matches the torch encoder to ~1e-6 and costs tens of microseconds per patch. It
does not import torch. Weights live in one .npz file (`save_weights` / `load_weights`), loaded with
`allow_pickle=False`; the shipped file is `policies/swae/swae.npz` (`load_shipped_encoder`).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.lib.stride_tricks import as_strided

from offroad_sim.encoder import CODE_DIM
from offroad_sim.footprint import FOOTPRINT, FootprintLayout

if TYPE_CHECKING:  # torch is imported lazily: the env's inference path never needs it
    import torch

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "policies" / "swae"
"""Folder of the shipped encoder: weights `swae.npz` and `model_card.json`."""

SHIPPED_WEIGHTS = SHIPPED_DIR / "swae.npz"
"""The weights the env loads by default."""

FORMAT_VERSION = 1
"""Version of the .npz weight layout written by `save_weights`."""


class SWAEWeightsError(OSError):
    """A weights file is missing, unreadable, corrupted or does not match the model; names the file."""


@dataclass(frozen=True)
class SWAEConfig:
    """Architecture and input scaling of the SWAE (stored with the weights).

    Attributes:
        rows, cols: patch size (must match the footprint layout; divisible by 8).
        channels: output channels of the three stride-2 encoder convolutions.
        decoder_hidden: width of the decoder's first linear layer.
        latent_dim: code length (the env needs CODE_DIM = 16).
        input_scale: metres of relative elevation that map to 1.0 at the network input.
        prior: latent prior; only "uniform" (U[-1, 1]^latent_dim) is implemented.
    """

    rows: int = FOOTPRINT.rows
    cols: int = FOOTPRINT.cols
    channels: tuple[int, int, int] = (8, 16, 32)
    decoder_hidden: int = 256
    latent_dim: int = CODE_DIM
    input_scale: float = 0.25
    prior: str = "uniform"

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(int(c) for c in self.channels))
        if self.rows % 8 or self.cols % 8 or self.rows < 8 or self.cols < 8:
            raise ValueError(f"patch {self.rows} x {self.cols} must be a positive multiple of 8 on each side")
        if len(self.channels) != 3 or min(self.channels) < 1:
            raise ValueError(f"channels must be three positive ints, got {self.channels}")
        if self.prior != "uniform":
            raise ValueError(f"unknown prior {self.prior!r}; only 'uniform' (U[-1,1]^d) is implemented")
        if not self.input_scale > 0 or self.latent_dim < 1 or self.decoder_hidden < 1:
            raise ValueError("input_scale, latent_dim and decoder_hidden must be positive")

    @property
    def bottleneck(self) -> tuple[int, int, int]:
        """(channels, rows, cols) of the last encoder feature map."""
        return self.channels[2], self.rows // 8, self.cols // 8

    def to_dict(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "channels": list(self.channels)}


# ------------------------------------------------------------------------------------------ torch model
@functools.cache
def _net_class() -> type:
    """The torch module class (defined on first use so that importing this module never imports torch)."""
    import torch
    from torch import nn

    class SWAENet(nn.Module):
        """Encoder + decoder; `encode` gives codes in (-1, 1), `decode` patches in INPUT_SCALE units."""

        def __init__(self, config: SWAEConfig) -> None:
            super().__init__()
            self.config = config
            c1, c2, c3 = config.channels
            self.encoder = nn.Sequential(
                nn.Conv2d(1, c1, 4, stride=2, padding=1), nn.ReLU(),
                nn.Conv2d(c1, c2, 4, stride=2, padding=1), nn.ReLU(),
                nn.Conv2d(c2, c3, 4, stride=2, padding=1), nn.ReLU(),
                nn.Flatten(),
                nn.Linear(c3 * (config.rows // 8) * (config.cols // 8), config.latent_dim),
                nn.Tanh(),
            )
            self.decoder_fc = nn.Sequential(
                nn.Linear(config.latent_dim, config.decoder_hidden), nn.ReLU(),
                nn.Linear(config.decoder_hidden, c3 * (config.rows // 8) * (config.cols // 8)), nn.ReLU(),
            )
            self.decoder_conv = nn.Sequential(
                nn.ConvTranspose2d(c3, c3, 4, stride=2, padding=1), nn.ReLU(),
                nn.ConvTranspose2d(c3, c2, 4, stride=2, padding=1), nn.ReLU(),
                nn.ConvTranspose2d(c2, c1, 4, stride=2, padding=1), nn.ReLU(),
                nn.Conv2d(c1, 1, 3, padding=1),
            )

        def encode(self, x: torch.Tensor) -> torch.Tensor:
            """(N, rows, cols) scaled patches -> (N, latent_dim) codes."""
            return self.encoder(x[:, None])

        def decode(self, z: torch.Tensor) -> torch.Tensor:
            """(N, latent_dim) codes -> (N, rows, cols) scaled patches."""
            h = self.decoder_fc(z).view(len(z), *self.config.bottleneck)
            return self.decoder_conv(h)[:, 0]

        def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            z = self.encode(x)
            return z, self.decode(z)

    return SWAENet


def build_net(config: SWAEConfig | None = None, seed: int = 0) -> Any:
    """A freshly initialised torch SWAE (initialisation seeded by `seed`)."""
    import torch

    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return _net_class()(config or SWAEConfig())


def sample_prior(n: int, dim: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """`n` samples of the prior U[-1, 1]^dim."""
    import torch

    return torch.rand(n, dim, generator=generator) * 2 - 1


def random_directions(n_projections: int, dim: int, generator: torch.Generator | None = None) -> torch.Tensor:
    """(n_projections, dim) directions drawn uniformly on the unit sphere."""
    import torch

    theta = torch.randn(n_projections, dim, generator=generator)
    return theta / theta.norm(dim=1, keepdim=True)


def sliced_wasserstein(z: torch.Tensor, prior: torch.Tensor, directions: torch.Tensor) -> torch.Tensor:
    """Sliced squared 2-Wasserstein distance between two equally sized point sets.

    Both (N, d) sets are projected on each (K, d) direction; each 1-D optimal transport is solved by sorting,
    and the squared differences of the sorted projections are averaged over points and directions.
    """
    if z.shape != prior.shape:
        raise ValueError(f"point sets must have the same shape, got {tuple(z.shape)} and {tuple(prior.shape)}")
    pz = (z @ directions.T).sort(dim=0).values
    pp = (prior @ directions.T).sort(dim=0).values
    return ((pz - pp) ** 2).mean()


def swae_loss(
    net: Any, x: torch.Tensor, lam: float, n_projections: int, l1_weight: float = 0.0,
    generator: torch.Generator | None = None,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Total SWAE loss on a batch of scaled patches and its terms (floats, for logging)."""
    z, recon = net(x)
    mse = ((recon - x) ** 2).mean()
    l1 = (recon - x).abs().mean()
    prior = sample_prior(len(z), z.shape[1], generator)
    sw = sliced_wasserstein(z, prior, random_directions(n_projections, z.shape[1], generator))
    total = mse + l1_weight * l1 + lam * sw
    return total, {"loss": float(total), "mse": float(mse), "l1": float(l1), "sw": float(sw)}


def reconstruct(net: Any, patches: np.ndarray, batch: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """(codes, reconstructions in metres) of (N, rows, cols) patches in metres, with the torch model."""
    import torch

    scale = net.config.input_scale
    codes, recons = [], []
    net.eval()
    with torch.no_grad():
        for i in range(0, len(patches), batch):
            x = torch.from_numpy(np.ascontiguousarray(patches[i:i + batch], dtype=np.float32)) / scale
            z, r = net(x)
            codes.append(z.numpy())
            recons.append(r.numpy() * scale)
    return np.concatenate(codes), np.concatenate(recons)


# ------------------------------------------------------------------------------------------ weight files
def save_weights(path: str | Path, net: Any, metadata: dict[str, Any] | None = None) -> None:
    """Write the model's config, float32 state dict and `metadata` (JSON-able) to one .npz file."""
    state = {f"state/{k}": v.detach().cpu().numpy().astype(np.float32) for k, v in net.state_dict().items()}
    header = {"format_version": FORMAT_VERSION, "config": net.config.to_dict(), "metadata": metadata or {}}
    path = Path(path)
    with open(path, "wb") as f:
        np.savez(f, header=np.array(json.dumps(header, sort_keys=True)), **state)


def load_weights(path: str | Path) -> tuple[SWAEConfig, dict[str, np.ndarray], dict[str, Any]]:
    """(config, state dict as float32 numpy arrays, metadata) from a file written by `save_weights`.

    Raises SWAEWeightsError naming the file when it is missing, not a valid weights file, or inconsistent.
    """
    path = Path(path)
    if not path.is_file():
        raise SWAEWeightsError(f"SWAE weights file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as f:
            header = json.loads(str(f["header"][()]))
            state = {k[len("state/"):]: np.asarray(f[k], dtype=np.float32) for k in f.files if k.startswith("state/")}
        if header.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"format_version {header.get('format_version')!r}, expected {FORMAT_VERSION}")
        config = SWAEConfig(**header["config"])
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise SWAEWeightsError(f"cannot read SWAE weights file {path}: {type(exc).__name__}: {exc}") from exc
    expected = {k: tuple(v.shape) for k, v in _expected_shapes(config).items()}
    got = {k: tuple(v.shape) for k, v in state.items()}
    if got != expected:
        bad = sorted(set(expected) ^ set(got) | {k for k in expected.keys() & got.keys() if expected[k] != got[k]})
        raise SWAEWeightsError(f"SWAE weights file {path} does not match its config; bad entries: {bad[:5]}")
    if not all(np.isfinite(v).all() for v in state.values()):
        raise SWAEWeightsError(f"SWAE weights file {path} holds non-finite weights")
    return config, state, header.get("metadata", {})


@functools.cache
def _expected_shapes_cached(config: SWAEConfig) -> dict[str, tuple[int, ...]]:
    c1, c2, c3 = config.channels
    flat = c3 * (config.rows // 8) * (config.cols // 8)
    d, hdn = config.latent_dim, config.decoder_hidden
    return {
        "encoder.0.weight": (c1, 1, 4, 4), "encoder.0.bias": (c1,),
        "encoder.2.weight": (c2, c1, 4, 4), "encoder.2.bias": (c2,),
        "encoder.4.weight": (c3, c2, 4, 4), "encoder.4.bias": (c3,),
        "encoder.7.weight": (d, flat), "encoder.7.bias": (d,),
        "decoder_fc.0.weight": (hdn, d), "decoder_fc.0.bias": (hdn,),
        "decoder_fc.2.weight": (flat, hdn), "decoder_fc.2.bias": (flat,),
        "decoder_conv.0.weight": (c3, c3, 4, 4), "decoder_conv.0.bias": (c3,),
        "decoder_conv.2.weight": (c3, c2, 4, 4), "decoder_conv.2.bias": (c2,),
        "decoder_conv.4.weight": (c2, c1, 4, 4), "decoder_conv.4.bias": (c1,),
        "decoder_conv.6.weight": (1, c1, 3, 3), "decoder_conv.6.bias": (1,),
    }


def _expected_shapes(config: SWAEConfig) -> dict[str, np.ndarray]:
    return {k: np.empty(s, dtype=np.float32) for k, s in _expected_shapes_cached(config).items()}


def load_net(path: str | Path) -> Any:
    """The torch SWAE (encoder and decoder) stored in a weights file, in eval mode."""
    import torch

    config, state, _ = load_weights(path)
    net = _net_class()(config)
    net.load_state_dict({k: torch.from_numpy(v) for k, v in state.items()})
    return net.eval()


# ------------------------------------------------------------------------------------------ numpy inference
def _conv4s2(x: np.ndarray, weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """ReLU(conv 4x4, stride 2, zero padding 1) of channels-last (N, H, W, C) x; weight (16*C, C_out)."""
    n, h, w, c = x.shape
    padded = np.zeros((n, h + 2, w + 2, c), dtype=np.float32)
    padded[:, 1:-1, 1:-1] = x
    sn, sh, sw, sc = padded.strides
    ho, wo = h // 2, w // 2
    cols = as_strided(padded, (n, ho, wo, 4, 4, c), (sn, 2 * sh, 2 * sw, sh, sw, sc), writeable=False)
    out = cols.reshape(n * ho * wo, 16 * c) @ weight
    out += bias
    np.maximum(out, 0.0, out=out)
    return out.reshape(n, ho, wo, -1)


class SWAEEncoder:
    """The trained SWAE encoder as a `TerrainEncoder`: numpy only, deterministic, picklable.

    `encode(patches)` maps (N, rows, cols) float32 relative elevations (metres) to (N, 16) float32 codes in
    [-1, 1] (tanh output; the training prior is U[-1, 1]^16). Batched: one call encodes all N patches.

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
        f32 = functools.partial(np.ascontiguousarray, dtype=np.float32)
        # Convolutions: torch (C_out, C_in, kh, kw) -> (kh * kw * C_in, C_out), matching the im2col order.
        self._convs = [
            (f32(state[f"encoder.{i}.weight"].transpose(2, 3, 1, 0).reshape(-1, state[f"encoder.{i}.weight"].shape[0])),
             f32(state[f"encoder.{i}.bias"]))
            for i in (0, 2, 4)
        ]
        # Linear: torch flattens (C, H, W); the numpy path holds (H, W, C).
        c3, h3, w3 = config.bottleneck
        fc = state["encoder.7.weight"].reshape(config.latent_dim, c3, h3, w3).transpose(0, 2, 3, 1)
        self._fc_weight = f32(fc.reshape(config.latent_dim, -1).T)
        self._fc_bias = f32(state["encoder.7.bias"])
        self._inv_scale = np.float32(1.0 / config.input_scale)

    @classmethod
    def from_file(cls, path: str | Path, layout: FootprintLayout = FOOTPRINT) -> SWAEEncoder:
        """Load the encoder part of a weights file (SWAEWeightsError naming the file on failure)."""
        config, state, _ = load_weights(path)
        return cls(config, state, layout, source=str(path))

    def encode(self, patches: np.ndarray) -> np.ndarray:
        """(N, rows, cols) patches in metres -> (N, 16) float32 codes in [-1, 1]."""
        x = np.asarray(patches, dtype=np.float32)
        if x.ndim != 3 or x.shape[1:] != (self.config.rows, self.config.cols):
            raise ValueError(f"expected (N, {self.config.rows}, {self.config.cols}) patches, got {x.shape}")
        h = (x * self._inv_scale)[..., None]
        for weight, bias in self._convs:
            h = _conv4s2(h, weight, bias)
        z = h.reshape(len(x), -1) @ self._fc_weight
        z += self._fc_bias
        return np.tanh(z, out=z)

    def __repr__(self) -> str:
        return f"SWAEEncoder(source={self.source!r}, channels={self.config.channels})"


def load_shipped_encoder(layout: FootprintLayout = FOOTPRINT) -> SWAEEncoder:
    """The shipped, trained encoder (`policies/swae/swae.npz`); no network access, no training."""
    return SWAEEncoder.from_file(SHIPPED_WEIGHTS, layout)


# ------------------------------------------------------------------------------------------ evaluation helpers
def pca_fit(patches: np.ndarray, n_components: int = CODE_DIM) -> tuple[np.ndarray, np.ndarray]:
    """(mean (D,), components (n_components, D)) of flattened patches, by SVD in float64."""
    flat = patches.reshape(len(patches), -1).astype(np.float64)
    mean = flat.mean(axis=0)
    cov = (flat - mean).T @ (flat - mean) / len(flat)
    values, vectors = np.linalg.eigh(cov)
    return mean, vectors[:, ::-1][:, :n_components].T.copy()


def pca_reconstruct(patches: np.ndarray, mean: np.ndarray, components: np.ndarray) -> np.ndarray:
    """Project patches on the PCA subspace and back (same shape, float64)."""
    flat = patches.reshape(len(patches), -1).astype(np.float64) - mean
    return ((flat @ components.T) @ components + mean).reshape(patches.shape)


def knn_predict(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray, k: int = 5,
                chunk: int = 512) -> np.ndarray:
    """Majority vote of the k nearest (Euclidean) training points; ties go to the nearest neighbour's class."""
    train_x = train_x.astype(np.float64)
    sq = (train_x**2).sum(axis=1)
    n_classes = int(train_y.max()) + 1
    out = np.empty(len(test_x), dtype=np.int64)
    for i in range(0, len(test_x), chunk):
        q = test_x[i:i + chunk].astype(np.float64)
        d = sq[None] - 2 * q @ train_x.T
        idx = np.argpartition(d, k - 1, axis=1)[:, :k]
        order = np.take_along_axis(d, idx, axis=1).argsort(axis=1)
        idx = np.take_along_axis(idx, order, axis=1)
        votes = train_y[idx]
        counts = np.stack([(votes == c).sum(axis=1) for c in range(n_classes)], axis=1)
        # Add a small bonus to the nearest neighbour's class to break ties deterministically.
        counts = counts + 0.5 * (np.arange(n_classes)[None] == votes[:, :1])
        out[i:i + chunk] = counts.argmax(axis=1)
    return out


def logistic_regression_predict(train_x: np.ndarray, train_y: np.ndarray, test_x: np.ndarray,
                                steps: int = 500, lr: float = 0.5, l2: float = 1e-4) -> np.ndarray:
    """Multinomial logistic regression (standardised inputs, full-batch gradient descent with momentum)."""
    mean, std = train_x.mean(axis=0), train_x.std(axis=0) + 1e-8
    x = np.hstack([(train_x - mean) / std, np.ones((len(train_x), 1))])
    n_classes = int(train_y.max()) + 1
    onehot = np.eye(n_classes)[train_y]
    w = np.zeros((x.shape[1], n_classes))
    velocity = np.zeros_like(w)
    for _ in range(steps):
        logits = x @ w
        logits -= logits.max(axis=1, keepdims=True)
        p = np.exp(logits)
        p /= p.sum(axis=1, keepdims=True)
        grad = x.T @ (p - onehot) / len(x) + l2 * w
        velocity = 0.9 * velocity - lr * grad
        w += velocity
    xt = np.hstack([(test_x - mean) / std, np.ones((len(test_x), 1))])
    return (xt @ w).argmax(axis=1)
