"""Evaluation of SWAE weights on the encoder's datasets: held-out per-kind reconstruction MSE against a PCA-16
baseline fit on the same training patches, latent statistics, numpy vs torch agreement, encode time per patch,
k-NN / logistic-regression terrain-kind accuracy from the 16-d code (`evaluate`), and a figure of held-out
patches with their reconstructions (`write_png`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from offroad_sim.terrain_code.baselines import knn_predict, logistic_regression_predict, pca_fit, pca_reconstruct
from offroad_sim.terrain_code.data import FootprintDataset
from offroad_sim.terrain_code.inference import SWAEEncoder
from offroad_sim.terrain_code.weights import load_net


def per_kind_mse(data: FootprintDataset, recon: np.ndarray) -> dict[str, float]:
    """Mean squared error (m^2) of reconstructions, per terrain kind."""
    return {
        k: float(((recon[data.labels == i] - data.patches[data.labels == i]) ** 2).mean())
        for i, k in enumerate(data.kinds)
    }


def encode_timing(encoder: SWAEEncoder, patches: np.ndarray, repeats: int = 2000) -> dict[str, float]:
    """Median single-patch encode time and per-patch time of a 256-patch batch, microseconds."""
    one = patches[:1]
    for _ in range(200):
        encoder.encode(one)
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        encoder.encode(one)
        samples.append(time.perf_counter() - t)
    batch = patches[:256]
    t = time.perf_counter()
    for _ in range(20):
        encoder.encode(batch)
    batched = (time.perf_counter() - t) / (20 * len(batch))
    return {
        "single_patch_median_us": round(float(np.median(samples)) * 1e6, 2),
        "single_patch_p90_us": round(float(np.percentile(samples, 90)) * 1e6, 2),
        "batched_256_per_patch_us": round(batched * 1e6, 2),
    }


def evaluate(weights: str, train: FootprintDataset, val: FootprintDataset, knn_k: int = 5) -> dict[str, Any]:
    """All evaluation figures of a weights file on the given splits (see module docstring)."""
    from offroad_sim.terrain_code.torch_model import reconstruct  # torch only for evaluation

    encoder = SWAEEncoder.from_file(weights)
    net = load_net(weights)
    z_val, recon_val = reconstruct(net, val.patches)
    z_val_np = encoder.encode(val.patches)
    z_train = encoder.encode(train.patches)
    mean, comp = pca_fit(train.patches)
    pca_val = pca_reconstruct(val.patches, mean, comp)
    pca_train_codes = (train.patches.reshape(len(train), -1) - mean) @ comp.T
    pca_val_codes = (val.patches.reshape(len(val), -1) - mean) @ comp.T
    swae_mse, pca_mse = per_kind_mse(val, recon_val), per_kind_mse(val, pca_val)

    def accuracy(pred: np.ndarray) -> dict[str, float]:
        out = {"overall": float((pred == val.labels).mean())}
        out.update({k: float((pred[val.labels == i] == i).mean()) for i, k in enumerate(val.kinds)})
        return out

    return {
        "weights": str(weights),
        "data": {
            "train_patches": len(train),
            "heldout_patches": len(val),
            "kinds": list(val.kinds),
            "train_seeds": [int(train.seeds.min()), int(train.seeds.max())],
            "heldout_seeds": [int(val.seeds.min()), int(val.seeds.max())],
        },
        "reconstruction_mse_m2": {
            "swae": swae_mse,
            "pca16": pca_mse,
            "swae_beats_pca16_on_every_kind": all(swae_mse[k] < pca_mse[k] for k in val.kinds),
        },
        "classification_accuracy_heldout": {
            f"knn{knn_k}_swae": accuracy(knn_predict(z_train, train.labels, z_val_np, knn_k)),
            "logreg_swae": accuracy(logistic_regression_predict(z_train, train.labels, z_val_np)),
            f"knn{knn_k}_pca16": accuracy(knn_predict(pca_train_codes, train.labels, pca_val_codes, knn_k)),
        },
        "latent_heldout": {
            "mean": np.round(z_val_np.mean(0), 3).tolist(),
            "std": np.round(z_val_np.std(0), 3).tolist(),
            "min": float(z_val_np.min()),
            "max": float(z_val_np.max()),
            "prior_std_uniform": round(1 / np.sqrt(3), 3),
            "sliced_w2_to_prior": _sw_to_prior(z_val_np),
        },
        "numpy_vs_torch_max_abs_diff": float(np.abs(z_val - z_val_np).max()),
        "encode_time": encode_timing(encoder, val.patches),
    }


def _sw_to_prior(codes: np.ndarray, n_projections: int = 256, seed: int = 0) -> float:
    """SW_2^2 between codes and as many U[-1,1]^d samples (numpy, fixed seed)."""
    rng = np.random.default_rng(seed)
    prior = rng.uniform(-1, 1, codes.shape)
    theta = rng.standard_normal((n_projections, codes.shape[1]))
    theta /= np.linalg.norm(theta, axis=1, keepdims=True)
    return float(((np.sort(codes @ theta.T, 0) - np.sort(prior @ theta.T, 0)) ** 2).mean())


def write_png(weights: str, val: FootprintDataset, path: str, per_kind: int = 4) -> None:
    """A grid: for each kind, `per_kind` held-out patches (top) above their SWAE and PCA-16 reconstructions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from offroad_sim.terrain_code.torch_model import reconstruct

    net = load_net(weights)
    rng = np.random.default_rng(0)
    picks = [rng.choice(np.flatnonzero(val.labels == i), per_kind, replace=False) for i in range(len(val.kinds))]
    fig, axes = plt.subplots(3 * len(val.kinds), per_kind, figsize=(2.2 * per_kind, 2.2 * 3 * len(val.kinds)))
    for i, (kind, idx) in enumerate(zip(val.kinds, picks, strict=True)):
        patches = val.patches[idx]
        _, recon = reconstruct(net, patches)
        for j in range(per_kind):
            lim = max(0.05, float(np.abs(patches[j]).max()))
            for r, (img, name) in enumerate(((patches[j], "patch"), (recon[j], "SWAE"))):
                ax = axes[3 * i + r, j]
                ax.imshow(img, cmap="terrain", vmin=-lim, vmax=lim)
                ax.set_xticks([]), ax.set_yticks([])
                ax.set_title(
                    f"{kind} {name}" + (f" mse {((img - patches[j]) ** 2).mean():.1e}" if r else ""), fontsize=7
                )
            ax = axes[3 * i + 2, j]
            ax.imshow(recon[j] - patches[j], cmap="coolwarm", vmin=-0.05, vmax=0.05)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_title(f"{kind} error (+-5 cm)", fontsize=7)
    fig.suptitle(
        "Held-out footprints (32 x 32, 0.1 m; top = ahead) vs SWAE reconstructions; colour range per patch +-max|h|",
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
