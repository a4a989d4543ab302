"""The torch SWAE (`SWAENet`): encoder and decoder of `offroad_sim.terrain_code.network` (which documents the
architecture), and its construction (`build_net`, `net_from_state`) and use (`reconstruct`). This module imports
torch; nothing on the env's inference path imports it.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from offroad_sim.terrain_code.network import (
    GAIN_INIT,
    TEXTURE_EPS,
    SWAEConfig,
    deplane_projector_f32,
    pca_coefficient_fit,
)


def _zero_linear(n_in: int, n_out: int, bias: bool = True) -> nn.Linear:
    """A linear layer whose weight (and bias) start at zero (a residual branch's output layer)."""
    layer = nn.Linear(n_in, n_out, bias=bias)
    nn.init.zeros_(layer.weight)
    if layer.bias is not None:
        nn.init.zeros_(layer.bias)
    return layer


class SWAENet(nn.Module):
    """Encoder + decoder; `encode` gives codes in (-1, 1), `decode` patches in input_scale units."""

    pca_mean: torch.Tensor
    pca_components: torch.Tensor
    pca_std: torch.Tensor
    deplane: torch.Tensor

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
            nn.Conv2d(1, c1, 4, stride=4),
            nn.ReLU(),
            nn.Conv2d(c1, c2, 2, stride=2),
            nn.ReLU(),
            nn.Flatten(),
        )
        self.res_fc = _zero_linear(config.residual_features, d)
        if config.texture_features:
            self.res_texture = _zero_linear(4, d, bias=False)
            self.register_buffer("deplane", torch.from_numpy(deplane_projector_f32().copy()), persistent=False)
        # Decoder residual h(z), zero-initialised output.
        hdn = config.decoder_hidden
        hidden = (nn.Linear(d, hdn), nn.ReLU(), nn.Linear(hdn, hdn), nn.ReLU())
        self.decoder_mlp = nn.Sequential(*hidden, _zero_linear(hdn, p))
        # Auxiliary head (training only): the patch's block roughness map (`roughness_target`) from the code.
        self.roughness_head = nn.Sequential(
            nn.Linear(d, 64),
            nn.ReLU(),
            nn.Linear(64, config.roughness_blocks**2),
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
        """(codes, reconstructions) of (N, rows, cols) scaled patches."""
        z = self.encode(x)
        return z, self.decode(z)


def build_net(config: SWAEConfig | None = None, seed: int = 0, patches: np.ndarray | None = None) -> SWAENet:
    """A freshly initialised torch SWAE (initialisation seeded by `seed`).

    With `patches` (N, rows, cols) in metres, the PCA part is fit on them (as `train_swae` does); without,
    it holds a placeholder (zero mean, first pixel axes, unit std), e.g. for tests.
    """
    config = config or SWAEConfig()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        net = SWAENet(config)
    if patches is not None:
        net.set_pca(*pca_coefficient_fit(np.asarray(patches, dtype=np.float32) / config.input_scale, config.latent_dim))
    return net


def reconstruct(net: SWAENet, patches: np.ndarray, batch: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """(codes, reconstructions in metres) of (N, rows, cols) patches in metres, with the torch model."""
    scale = net.config.input_scale
    codes, recons = [], []
    net.eval()
    with torch.no_grad():
        for i in range(0, len(patches), batch):
            x = torch.from_numpy(np.ascontiguousarray(patches[i : i + batch], dtype=np.float32)) / scale
            z, r = net(x)
            codes.append(z.numpy())
            recons.append(r.numpy() * scale)
    return np.concatenate(codes), np.concatenate(recons)


def net_from_state(config: SWAEConfig, state: dict[str, np.ndarray]) -> SWAENet:
    """The torch SWAE with `config`, holding the float32 `state` dict (e.g. from a weights file), eval mode."""
    net = SWAENet(config)
    net.load_state_dict({k: torch.from_numpy(v) for k, v in state.items()})
    return net.eval()
