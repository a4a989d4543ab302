"""Shared fixtures of the terrain-code tests: footprint-like patches and a weights file of a randomised net."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from offroad_sim.footprint import FOOTPRINT
from offroad_sim.terrain_code.torch_model import build_net
from offroad_sim.terrain_code.weights import save_weights


@pytest.fixture(autouse=True)
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="package")
def patches() -> np.ndarray:
    """Footprints-like patches: a random slope, bumps and a dome, in metres."""
    rng = np.random.default_rng(0)
    fwd, lat = np.meshgrid(FOOTPRINT.forward, FOOTPRINT.lateral, indexing="ij")
    out = []
    for _ in range(64):
        gx, gy = rng.normal(0, 0.1, 2)
        height, centre_fwd, centre_lat = rng.uniform(0, 0.3), rng.uniform(-0.5, 2), rng.uniform(-1, 1)
        dome = height * np.exp(-((fwd - centre_fwd) ** 2 + (lat - centre_lat) ** 2) / 0.1)
        out.append(gx * fwd + gy * lat + dome + rng.normal(0, 0.01, fwd.shape))
    return np.asarray(out, dtype=np.float32)


def _randomised(patches: np.ndarray, seed: int = 7):
    """A net with PCA fit on `patches` and random (non-zero) residual output layers, so that every branch of
    the encoder and decoder contributes (at initialisation the residual outputs are exactly zero)."""
    net = build_net(seed=seed, patches=patches)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for layer, std in ((net.res_fc, 0.05), (net.decoder_mlp[4], 0.02), (net.res_texture, 0.05)):
            layer.weight.normal_(0, std, generator=gen)
            if layer.bias is not None:
                layer.bias.normal_(0, std, generator=gen)
        net.gain.mul_(1 + 0.1 * torch.randn(net.gain.shape, generator=gen))
    return net


@pytest.fixture
def randomised_net(patches):
    """A net with PCA fit on `patches` and random residual output layers (see `_randomised`)."""
    return _randomised(patches)


@pytest.fixture(scope="package")
def random_weights(tmp_path_factory, patches) -> Path:
    path = tmp_path_factory.mktemp("w") / "random.npz"
    save_weights(path, _randomised(patches), {"note": "untrained"})
    return path
