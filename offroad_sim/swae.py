"""Sliced-Wasserstein Autoencoder (Kolouri et al. 2018) terrain encoder: footprint patch -> 16-d code.

A PCA-initialised residual SWAE (see docs/swae.md for the reasoning behind every choice):

* Input: a (32, 32) footprint patch (`offroad_sim.footprint.FOOTPRINT`) of relative elevations in metres,
  divided by the fixed `input_scale` = 0.25 m, so inputs are O(1).
* PCA part (fit on the training patches by `train_swae`, stored in the weights as frozen buffers): mean
  mu (1024), the 16 leading components V (16 x 1024) and the standard deviation s_k of each coefficient.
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
* Loss: mean squared reconstruction error (optionally kind-balanced, see `train_swae`; + `l1_weight` x mean
  absolute error), in `input_scale` units, plus `lam` x SW_2^2(codes, prior samples) over `n_projections`
  random unit directions (each 1-D problem solved exactly by sorting both projected sets), plus
  `roughness_weight` x the error of a training-only head that predicts the patch's block roughness
  (`roughness_target`) from the code.
* Training (`train_swae`): a joint phase on that loss, then optionally a decoder-only refit with the encoder
  frozen (the codes, and so the env's observations, do not change).

Inference in the env uses `SWAEEncoder`, a pure-numpy re-implementation of the encoder (stride == kernel
convolutions as reshape/transpose + one matmul each, float32, scale/gain/mean folded into the weights) that
matches the torch encoder to ~1e-5 and costs a few tens of microseconds per patch. It does not import torch.
Weights live in one .npz file (`save_weights` / `load_weights`), loaded with `allow_pickle=False`; the
shipped file is `policies/swae/swae.npz` (`load_shipped_encoder`).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from offroad_sim.encoder import CODE_DIM
from offroad_sim.footprint import FOOTPRINT, FootprintLayout

if TYPE_CHECKING:  # torch is imported lazily: the env's inference path never needs it
    import torch

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "policies" / "swae"
"""Folder of the shipped encoder: weights `swae.npz` and `model_card.json`."""

SHIPPED_WEIGHTS = SHIPPED_DIR / "swae.npz"
"""The weights the env loads by default."""

FORMAT_VERSION = 2
"""Version of the .npz weight layout written by `save_weights` (2: PCA-initialised residual SWAE)."""

GAIN_INIT = 0.851
"""Initial per-dimension gain a: tanh(0.851 u) approximates 2 Phi(u) - 1 (max error ~0.01 on u ~ N(0, 1)),
so whitened PCA coefficients become roughly U[-1, 1] codes, the prior."""


class SWAEWeightsError(OSError):
    """A weights file is missing, unreadable, corrupted or does not match the model; names the file."""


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
    bumps, higher on rocks. Parameter-free; the numpy encoder computes it from its block matrix directly.
    """
    x = np.asarray(patches, dtype=np.float32)
    n, rows, cols = x.shape
    blocks = x.reshape(n, rows // 4, 4, cols // 4, 4).transpose(0, 1, 3, 2, 4).reshape(-1, 16)
    return _texture_from_blocks(blocks, n, rows, cols, np.float32(1.0 / input_scale ** 2), _projector32())


@functools.cache
def _projector32() -> np.ndarray:
    return np.ascontiguousarray(_deplane_projector(), dtype=np.float32)


def _texture_from_blocks(blocks: np.ndarray, n: int, rows: int, cols: int, inv_scale2: np.float32,
                         projector: np.ndarray) -> np.ndarray:
    r = blocks @ projector
    r *= r
    ms = r.reshape(n, 2, rows // 8, 2, (cols // 8) * 16).sum(axis=(2, 4)).reshape(n, 4)
    ms *= inv_scale2 / np.float32(rows * cols / 4)
    ms += np.float32(TEXTURE_EPS)
    out = np.log(ms, out=ms)
    out *= np.float32(0.25)
    out += np.float32(2.0)
    return out


# ------------------------------------------------------------------------------------------ torch model
@functools.cache
def _net_class() -> type:
    """The torch module class (defined on first use so that importing this module never imports torch)."""
    import torch
    from torch import nn

    class SWAENet(nn.Module):
        """Encoder + decoder; `encode` gives codes in (-1, 1), `decode` patches in input_scale units."""

        def __init__(self, config: SWAEConfig) -> None:
            super().__init__()
            self.config = config
            c1, c2 = config.res_channels
            d, p = config.latent_dim, config.pixels
            # PCA part (frozen buffers; `set_pca` fills them from training data). Placeholder until then:
            # zero mean, the first d pixel axes as components, unit std.
            self.register_buffer("pca_mean", torch.zeros(p))
            self.register_buffer("pca_components", torch.eye(d, p))
            self.register_buffer("pca_std", torch.ones(d))
            self.gain = nn.Parameter(torch.full((d,), GAIN_INIT))
            # Residual branch r(x): stride == kernel convolutions (cheap in numpy), zero-initialised output.
            self.res_conv = nn.Sequential(
                nn.Conv2d(1, c1, 4, stride=4), nn.ReLU(),
                nn.Conv2d(c1, c2, 2, stride=2), nn.ReLU(),
                nn.Flatten(),
            )
            self.res_fc = nn.Linear(config.residual_features, d)
            nn.init.zeros_(self.res_fc.weight)
            nn.init.zeros_(self.res_fc.bias)
            if config.texture_features:
                self.res_texture = nn.Linear(4, d, bias=False)
                nn.init.zeros_(self.res_texture.weight)
                self.register_buffer("deplane", torch.from_numpy(_deplane_projector().astype(np.float32)),
                                     persistent=False)
            # Decoder residual h(z), zero-initialised output.
            hdn = config.decoder_hidden
            self.decoder_mlp = nn.Sequential(
                nn.Linear(d, hdn), nn.ReLU(), nn.Linear(hdn, hdn), nn.ReLU(), nn.Linear(hdn, p),
            )
            nn.init.zeros_(self.decoder_mlp[4].weight)
            nn.init.zeros_(self.decoder_mlp[4].bias)
            # Auxiliary head (training only): the patch's block roughness map (`roughness_target`) from the code.
            self.roughness_head = nn.Sequential(
                nn.Linear(d, 64), nn.ReLU(), nn.Linear(64, config.roughness_blocks ** 2),
            )

        def set_pca(self, mean: np.ndarray, components: np.ndarray, std: np.ndarray) -> None:
            """Install a PCA fit (scaled units): mean (pixels,), components (d, pixels), coefficient std (d,)."""
            with torch.no_grad():
                self.pca_mean.copy_(torch.as_tensor(np.asarray(mean, dtype=np.float32)))
                self.pca_components.copy_(torch.as_tensor(np.asarray(components, dtype=np.float32)))
                self.pca_std.copy_(torch.as_tensor(np.asarray(std, dtype=np.float32)))

        def pre_activation(self, x: torch.Tensor) -> torch.Tensor:
            """a * V (x - mu) / s + r(x) for (N, rows, cols) scaled patches."""
            u = (x.flatten(1) - self.pca_mean) @ self.pca_components.T
            out = self.gain * u / self.pca_std + self.res_fc(self.res_conv(x[:, None]))
            if self.config.texture_features:
                out = out + self.res_texture(self.texture(x))
            return out

        def texture(self, x: torch.Tensor) -> torch.Tensor:
            """`texture_features` of (N, rows, cols) scaled patches (torch)."""
            n, rows, cols = x.shape
            blocks = x.reshape(n, rows // 4, 4, cols // 4, 4).permute(0, 1, 3, 2, 4).reshape(n, -1, 16)
            r = (blocks @ self.deplane).square().reshape(n, 2, rows // 8, 2, (cols // 8) * 16)
            ms = r.sum(dim=(2, 4)).reshape(n, 4) / (rows * cols / 4)
            return 0.25 * torch.log(ms + TEXTURE_EPS) + 2.0

        def encode(self, x: torch.Tensor) -> torch.Tensor:
            """(N, rows, cols) scaled patches -> (N, latent_dim) codes."""
            return torch.tanh(self.pre_activation(x))

        def decode(self, z: torch.Tensor) -> torch.Tensor:
            """(N, latent_dim) codes -> (N, rows, cols) scaled patches."""
            c = self.config
            eps = c.code_clip
            coeff = self.pca_std * torch.atanh(z.clamp(-1 + eps, 1 - eps)) / self.gain
            flat = self.pca_mean + coeff @ self.pca_components + self.decoder_mlp(z)
            return flat.view(len(z), c.rows, c.cols)

        def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            z = self.encode(x)
            return z, self.decode(z)

    return SWAENet


def pca_coefficient_fit(scaled_patches: np.ndarray, n_components: int) -> tuple[np.ndarray, ...]:
    """(mean, components, coefficient std) of PCA on (N, rows, cols) scaled patches (float64 fit)."""
    mean, comp = pca_fit(scaled_patches, n_components)
    coeff = (scaled_patches.reshape(len(scaled_patches), -1).astype(np.float64) - mean) @ comp.T
    return mean, comp, np.maximum(coeff.std(axis=0), 1e-6)


def build_net(config: SWAEConfig | None = None, seed: int = 0, patches: np.ndarray | None = None) -> Any:
    """A freshly initialised torch SWAE (initialisation seeded by `seed`).

    With `patches` (N, rows, cols) in metres, the PCA part is fit on them (as `train_swae` does); without,
    it holds a placeholder (zero mean, first pixel axes, unit std), e.g. for tests.
    """
    import torch

    config = config or SWAEConfig()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = _net_class()(config)
    if patches is not None:
        net.set_pca(*pca_coefficient_fit(np.asarray(patches, dtype=np.float32) / config.input_scale,
                                         config.latent_dim))
    return net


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


def roughness_target(
    patches: np.ndarray, blocks: int = 2, value_range: tuple[float, float] | None = None
) -> np.ndarray:
    """Block roughness map of (N, rows, cols) patches in metres: (N, blocks * blocks) float32.

    The 5-point Laplacian of the patch (interior samples, metres per sample^2) is cut into blocks x blocks
    tiles (forward-major); each entry is ln(RMS Laplacian of the tile + 1e-4 m) + 5, i.e. O(1) numbers that
    tell smooth (concrete ~ -0.5), bumpy (grass ~ +0.45) and rocky (~ +1.3) ground apart. With `value_range`
    (low, high) the entries are clipped to it.
    """
    p = np.asarray(patches, dtype=np.float64)
    lap = 4 * p[:, 1:-1, 1:-1] - p[:, :-2, 1:-1] - p[:, 2:, 1:-1] - p[:, 1:-1, :-2] - p[:, 1:-1, 2:]
    n, h, w = lap.shape
    th, tw = h // blocks, w // blocks
    tiles = lap[:, :th * blocks, :tw * blocks].reshape(n, blocks, th, blocks, tw)
    rms = np.sqrt((tiles**2).mean(axis=(2, 4))).reshape(n, -1)
    target = np.log(rms + 1e-4) + 5.0
    if value_range is not None:
        target = np.clip(target, *value_range)
    return target.astype(np.float32)


def reconstruction_loss(
    recon: torch.Tensor, x: torch.Tensor, l1_weight: float = 0.0, sample_weights: torch.Tensor | None = None
) -> tuple[torch.Tensor, dict[str, float]]:
    """wMSE(recon, x) + l1_weight * L1(recon, x) and its terms ("mse", "l1", "wmse" with weights, "loss").

    wMSE is the plain MSE, or with `sample_weights` (N,) the mean over patches of weight x patch MSE.
    """
    per_patch = ((recon - x) ** 2).flatten(1).mean(dim=1)
    mse = per_patch.mean()
    wmse = mse if sample_weights is None else (sample_weights * per_patch).mean()
    l1 = (recon - x).abs().mean()
    total = wmse + l1_weight * l1
    terms = {"mse": mse.item(), "l1": l1.item()}
    if sample_weights is not None:
        terms["wmse"] = wmse.item()
    terms["loss"] = total.item()
    return total, terms


def swae_loss(
    net: Any, x: torch.Tensor, lam: float, n_projections: int, l1_weight: float = 0.0,
    generator: torch.Generator | None = None, roughness: torch.Tensor | None = None,
    roughness_weight: float = 0.0, sample_weights: torch.Tensor | None = None,
) -> tuple[torch.Tensor, dict[str, float]]:
    """Total SWAE loss on a batch of scaled patches and its terms (floats, for logging).

    total = wMSE(recon, x) + l1_weight * L1(recon, x) + lam * SW_2^2(codes, prior)
            + roughness_weight * MSE(roughness_head(codes), roughness)   (last term only if given)

    wMSE is the plain MSE, or with `sample_weights` (N,) the mean over patches of weight x patch MSE
    (reported as "wmse"; "mse" stays the plain MSE).
    """
    z, recon = net(x)
    total, terms = reconstruction_loss(recon, x, l1_weight, sample_weights)
    prior = sample_prior(len(z), z.shape[1], generator)
    sw = sliced_wasserstein(z, prior, random_directions(n_projections, z.shape[1], generator))
    total = total + lam * sw
    terms["sw"] = sw.item()
    if roughness is not None and roughness_weight > 0:
        rough = ((net.roughness_head(z) - roughness) ** 2).mean()
        total = total + roughness_weight * rough
        terms["roughness"] = rough.item()
    terms["loss"] = total.item()
    return total, terms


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


def kind_balance_weights(
    labels: np.ndarray, baseline_mse: dict[int, float], relative: dict[int, float], power: float
) -> np.ndarray:
    """Per-patch loss weights (N,) float32, mean 1: (relative error of the kind)^power / baseline MSE of the kind.

    `baseline_mse[k]` is kind k's PCA-16 MSE, `relative[k]` its current MSE divided by that; power 0 gives
    the fixed balance (every kind's error counted relative to PCA-16).
    """
    w = np.array([relative[int(k)] ** power / baseline_mse[int(k)] for k in labels], dtype=np.float64)
    return (w / w.mean()).astype(np.float32)


def train_swae(
    patches: np.ndarray,
    config: SWAEConfig | None = None,
    epochs: int = 20,
    batch_size: int = 256,
    lr: float = 1e-3,
    lam: float = 0.1,
    n_projections: int = 64,
    l1_weight: float = 0.0,
    roughness_weight: float = 0.0,
    seed: int = 0,
    progress: bool = False,
    callback: Any = None,
    labels: np.ndarray | None = None,
    balance_power: float = 0.0,
    decoder_epochs: int = 0,
    decoder_lr: float = 3e-4,
) -> tuple[Any, list[dict[str, float]]]:
    """Train a SWAE on (N, rows, cols) patches in metres; returns (net in eval mode, per-epoch mean terms).

    The PCA part is fit on `patches` first (frozen afterwards); the gain, the residual branches and the
    roughness head are trained with Adam and a cosine learning-rate decay to 5% of `lr`. Every random draw
    (initialisation, shuffling, prior samples, projection directions) comes from generators seeded by
    `seed`, so a run is reproducible on the same machine and library versions. `callback(epoch, terms, net)`
    runs after each epoch (net in eval mode; it is put back in training mode afterwards); if it returns a
    dict, that dict is merged into the epoch's history entry.

    `labels` (N,) ints (terrain kind of each patch), if given, turn on the kind-balanced reconstruction
    loss: each patch's MSE is weighted by 1 / (PCA-16 training MSE of its kind), normalised to mean 1, i.e.
    the loss is the sum over kinds of each kind's error *relative to PCA-16*. Without it the rock kind
    (about 9x the PCA error of concrete) dominates the gradient and the smooth kinds are traded away.
    Labels are used by the loss only; the encoder never sees them.

    `balance_power` p > 0 makes the balance adaptive: before every epoch each kind's weight becomes
    (1 / PCA-16 MSE of the kind) x (its current training MSE / its PCA-16 MSE)^p, measured on a fixed probe
    of up to 2000 training patches per kind, so the kinds furthest behind PCA-16 get the most gradient (a
    soft minimax over kinds; p = 0 is the fixed balance).

    `decoder_epochs` > 0 adds a second phase after the `epochs` joint ones: the encoder is frozen (so the
    codes, and everything the env sees, stay exactly as the joint phase left them) and only the decoder's
    MLP h is refit to those codes with the (balanced) reconstruction loss alone, with a fresh Adam at
    `decoder_lr` (below `lr`: a fresh Adam's first steps at the joint phase's initial rate undo part of the
    fit) and cosine decay to 5%. History entries carry "phase": "joint" or "decoder"; epochs are numbered across both.
    """
    import torch

    config = config or SWAEConfig()
    net = build_net(config, seed, patches)
    data = torch.from_numpy(np.ascontiguousarray(patches, dtype=np.float32)) / config.input_scale
    rough_all = None
    if roughness_weight > 0:
        rough_all = torch.from_numpy(roughness_target(patches, config.roughness_blocks, config.roughness_range))
    balance = None if labels is None else _KindBalance(net, data, np.asarray(labels), balance_power, seed)
    gen = torch.Generator().manual_seed(seed + 1)
    steps_per_epoch = max(1, len(data) // batch_size)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=(epochs + decoder_epochs) * steps_per_epoch, desc="train SWAE", unit="batch")
    history: list[dict[str, float]] = []

    def run_phase(phase: str, n_epochs: int, params: list, rate: float, step_loss: Any) -> None:
        opt = torch.optim.Adam(params, lr=rate)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, n_epochs * steps_per_epoch),
                                                           eta_min=0.05 * rate)
        for epoch in range(n_epochs):
            weights = None if balance is None else balance.weights(refresh=epoch > 0)
            net.train()
            order = torch.randperm(len(data), generator=gen)
            sums: dict[str, float] = {}
            for step in range(steps_per_epoch):
                idx = order[step * batch_size:(step + 1) * batch_size]
                loss, terms = step_loss(idx, None if weights is None else weights[idx])
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + v
                if bar is not None:
                    bar.update()
                    if step % 20 == 0:
                        bar.set_postfix(phase=phase, epoch=len(history) + 1, mse=f"{terms['mse']:.5f}")
            history.append({"epoch": len(history) + 1, "phase": phase,
                            **{k: v / steps_per_epoch for k, v in sums.items()}})
            if callback is not None:
                extra = callback(len(history), history[-1], net.eval())
                if isinstance(extra, dict):
                    history[-1].update(extra)

    def joint_loss(idx: torch.Tensor, weights: torch.Tensor | None) -> tuple[torch.Tensor, dict[str, float]]:
        rough = rough_all[idx] if rough_all is not None else None
        return swae_loss(net, data[idx], lam, n_projections, l1_weight, gen, rough, roughness_weight, weights)

    run_phase("joint", epochs, [p for p in net.parameters() if p.requires_grad], lr, joint_loss)
    if decoder_epochs > 0:
        net.eval()
        with torch.no_grad():
            codes = torch.cat([net.encode(data[i:i + 4096]) for i in range(0, len(data), 4096)])
        if balance is not None:
            balance.codes = codes

        def decoder_loss(idx: torch.Tensor, weights: torch.Tensor | None) -> tuple[torch.Tensor, dict[str, float]]:
            return reconstruction_loss(net.decode(codes[idx]), data[idx], l1_weight, weights)

        decoder_params = {id(p) for p in net.decoder_mlp.parameters()}
        frozen = [p for p in net.parameters() if p.requires_grad and id(p) not in decoder_params]
        for p in frozen:
            p.requires_grad_(False)
        run_phase("decoder", decoder_epochs, list(net.decoder_mlp.parameters()), decoder_lr, decoder_loss)
        for p in frozen:
            p.requires_grad_(True)
    if bar is not None:
        bar.close()
    return net.eval(), history


class _KindBalance:
    """Per-patch weights of the kind-balanced reconstruction loss (see `train_swae`)."""

    def __init__(self, net: Any, data: Any, labels: np.ndarray, power: float, seed: int) -> None:
        import torch

        self.net, self.data, self.labels, self.power = net, data, labels, power
        self.codes = None  # set in the decoder phase: the frozen codes, so probes skip the encoder
        with torch.no_grad():
            err0 = ((net(data)[1] - data) ** 2).flatten(1).mean(dim=1).numpy()  # at initialisation: PCA-16
        self.baseline = {int(k): float(err0[labels == k].mean()) for k in np.unique(labels)}
        rng = np.random.default_rng(seed + 2)
        self.probe = {k: torch.from_numpy(np.sort(rng.permutation(np.flatnonzero(labels == k))[:2000]))
                      for k in self.baseline}
        self._weights = self._compute({k: 1.0 for k in self.baseline})

    def _compute(self, relative: dict[int, float]) -> Any:
        import torch

        return torch.from_numpy(kind_balance_weights(self.labels, self.baseline, relative, self.power))

    def weights(self, refresh: bool) -> Any:
        """The current weights (N,); with `refresh` and power > 0, first re-measured on the probe."""
        import torch

        if refresh and self.power > 0:
            self.net.eval()
            with torch.no_grad():
                relative = {}
                for k, i in self.probe.items():
                    recon = self.net.decode(self.codes[i]) if self.codes is not None else self.net(self.data[i])[1]
                    relative[k] = float(((recon - self.data[i]) ** 2).mean()) / self.baseline[k]
            self._weights = self._compute(relative)
        return self._weights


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
    c1, c2 = config.res_channels
    d, hdn, p = config.latent_dim, config.decoder_hidden, config.pixels
    return {
        "pca_mean": (p,), "pca_components": (d, p), "pca_std": (d,), "gain": (d,),
        "res_conv.0.weight": (c1, 1, 4, 4), "res_conv.0.bias": (c1,),
        "res_conv.2.weight": (c2, c1, 2, 2), "res_conv.2.bias": (c2,),
        "res_fc.weight": (d, config.residual_features), "res_fc.bias": (d,),
        **({"res_texture.weight": (d, 4)} if config.texture_features else {}),
        "decoder_mlp.0.weight": (hdn, d), "decoder_mlp.0.bias": (hdn,),
        "decoder_mlp.2.weight": (hdn, hdn), "decoder_mlp.2.bias": (hdn,),
        "decoder_mlp.4.weight": (p, hdn), "decoder_mlp.4.bias": (p,),
        "roughness_head.0.weight": (64, d), "roughness_head.0.bias": (64,),
        "roughness_head.2.weight": (config.roughness_blocks ** 2, 64),
        "roughness_head.2.bias": (config.roughness_blocks ** 2,),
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
            self._projector = _projector32()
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


TRAINING_ONLY_PREFIXES = ("decoder_mlp.", "roughness_head.")
"""State-dict entries that do not affect `SWAEEncoder.encode` (decoder and roughness head)."""


def encoder_fingerprint(state: dict[str, np.ndarray]) -> str:
    """sha256 (hex) of the tensors that determine the codes: the state dict without the training-only decoder
    and roughness head, so a decoder refit keeps the fingerprint and any change of the codes changes it."""
    digest = hashlib.sha256()
    for name in sorted(state):
        if not name.startswith(TRAINING_ONLY_PREFIXES):
            digest.update(name.encode())
            digest.update(np.ascontiguousarray(state[name], dtype=np.float32).tobytes())
    return digest.hexdigest()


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
