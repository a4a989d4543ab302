"""SWAE loss terms (torch, imported lazily): prior samples, the sliced Wasserstein distance, the reconstruction
loss and the training-only roughness target.

total = wMSE(recon, x) + l1_weight * L1 + lam * SW_2^2(codes, prior samples) + roughness_weight * roughness error,
in `input_scale` units. SW_2^2 averages over `n_projections` random unit directions, each 1-D problem solved
exactly by sorting both projected sets; the roughness error is that of a training-only head predicting the
patch's block roughness (`roughness_target`) from the code. wMSE is the plain MSE or, with per-patch weights,
the kind-balanced one (`offroad_sim.terrain_code.training`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    import torch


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
    tiles = lap[:, : th * blocks, : tw * blocks].reshape(n, blocks, th, blocks, tw)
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
    net: Any,
    x: torch.Tensor,
    lam: float,
    n_projections: int,
    l1_weight: float = 0.0,
    generator: torch.Generator | None = None,
    roughness: torch.Tensor | None = None,
    roughness_weight: float = 0.0,
    sample_weights: torch.Tensor | None = None,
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
