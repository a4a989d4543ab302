"""The SWAE encoder's training recipe (`python -m offroad_sim.encoder train`): settings, the run, its model card.

    from offroad_sim.terrain_code.recipe import EncoderRecipe, train_encoder

    card = train_encoder(EncoderRecipe(epochs=1, train_seeds=50), Path("runs/swae"))

The defaults are the shipped recipe (policies/swae/model_card.json records the command that made it).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from pathlib import Path
from typing import Any

from offroad_sim.terrain_code.data import DEFAULT_CACHE
from offroad_sim.terrain_code.network import SWAEConfig
from runkit.provenance import git_commit, versions

ENCODER_TEXT = ("z = tanh(a * V (x - mu) / s + r(x) + W_t t(x)); PCA-16 (mu, V, s: frozen, fit on the training "
                "patches), gain a (trained, init 0.851), r = conv4x4/4(1->16) relu conv2x2/2(16->32) relu "
                "linear(512->16, zero-init), t = 4 fixed quadrant texture features, W_t (16x4, zero-init)")  # fmt: skip
DECODER_TEXT = ("x_hat = mu + V^T (s * atanh(clip(z)) / a) + h(z), h = MLP 16->256->256->1024 (relu, last layer "
                "zero-initialised)")  # fmt: skip


@dataclasses.dataclass(frozen=True)
class EncoderRecipe:
    """Everything an encoder training run depends on (rates: Adam, cosine decay to 5%)."""

    train_seeds: int = 800
    """Training terrains per kind (seeds 0..N-1)."""
    val_seeds: int = 50
    """Held-out terrains per kind."""
    poses: int = 100
    """Footprints per terrain."""
    data_cache: str = str(DEFAULT_CACHE)
    """Folder caching built datasets ('' disables the cache)."""
    epochs: int = 5
    batch_size: int = 256
    decoder_epochs: int = 30
    decoder_lr: float = 3e-4
    lr: float = 1e-3
    lam: float = 0.01
    projections: int = 64
    l1_weight: float = 0.0
    roughness_weight: float = 0.001
    seed: int = 0
    threads: int = 1
    roughness_blocks: int = 1
    roughness_range: tuple[float, float] | None = None
    balance_power: float = 4.0
    balance_kinds: bool = True

    def network(self) -> SWAEConfig:
        """The architecture; ValueError for a bad combination."""
        if self.roughness_range is not None and not self.roughness_range[0] < self.roughness_range[1]:
            low, high = self.roughness_range
            raise ValueError(f"--roughness-range {low:g} {high:g}: LOW must be below HIGH")
        return SWAEConfig(roughness_blocks=self.roughness_blocks, roughness_range=self.roughness_range)


def heldout_monitor(val: Any, pca_mse: dict[str, float]) -> Any:
    """The per-epoch callback of train_swae: prints and returns the held-out MSE per kind (monitoring only:
    nothing is selected on it)."""
    from offroad_sim.terrain_code.evaluation import per_kind_mse
    from offroad_sim.terrain_code.torch_model import reconstruct

    def heldout(epoch: int, terms: dict[str, float], net: Any) -> dict[str, float]:
        _, recon = reconstruct(net, val.patches)
        mse = per_kind_mse(val, recon)
        line = " ".join(f"{k} {v:.3e} ({'<' if v < pca_mse[k] else '>='} PCA)" for k, v in mse.items())
        sw = f" sw {terms['sw']:.4f}" if "sw" in terms else ""
        print(f"epoch {epoch} ({terms['phase']}): train mse {terms['mse']:.5f}{sw} | held-out MSE {line}", flush=True)
        return {f"heldout_mse_{k}": v for k, v in mse.items()}

    return heldout


def loss_text(recipe: EncoderRecipe) -> str:
    """The model card's description of the reconstruction loss."""
    if not recipe.balance_kinds:
        return "plain MSE"
    power = f", times (current kind MSE / PCA-16 MSE)^{recipe.balance_power:g} per epoch"
    return ("kind-balanced MSE: patch MSE / PCA-16 training MSE of its kind, mean-1 weights"
            + (power if recipe.balance_power > 0 else ""))  # fmt: skip


def model_card(recipe: EncoderRecipe, net: Any, data: tuple[Any, Any], report: dict[str, Any], history: list,
               provenance: dict[str, Any]) -> dict[str, Any]:  # fmt: skip
    """The model card of a trained encoder (`data`: the training and held-out datasets; `provenance`: command,
    commit, weights file facts and training time)."""
    train, val = data
    r = recipe
    return {
        "model": "SWAE terrain encoder (Kolouri et al. 2018), offroad_sim.terrain_code", **provenance,
        "versions": versions(), "seed": r.seed,
        "architecture": net.config.to_dict() | {"encoder": ENCODER_TEXT, "decoder": DECODER_TEXT,
                                                "init": "decode(encode(x)) == PCA-16 reconstruction at initialisation"},
        "input_scale_m": net.config.input_scale, "code_range": "[-1, 1] (tanh output)",
        "prior": "uniform on [-1, 1]^16",
        "lambda": r.lam, "K_projections": r.projections, "l1_weight": r.l1_weight,
        "roughness_weight": r.roughness_weight, "reconstruction_loss": loss_text(r), "balance_power": r.balance_power,
        "optimiser": {"name": "Adam", "lr": r.lr, "schedule": "cosine to 5%", "epochs": r.epochs,
                      "decoder_epochs": r.decoder_epochs, "decoder_lr": r.decoder_lr, "batch_size": r.batch_size,
                      "decoder_phase": "encoder frozen, decoder MLP h refit (reconstruction loss only, fresh Adam)"},
        "data": {"train_patches": len(train), "heldout_patches": len(val), "kinds": list(train.kinds),
                 "train_seeds": f"{int(train.seeds.min())}..{int(train.seeds.max())} per kind",
                 "heldout_seeds": f"{int(val.seeds.min())}..{int(val.seeds.max())} per kind",
                 "poses_per_terrain": r.poses, "seed_pool": "terrains.TRAINING_SEEDS only"},
        "heldout_reconstruction_mse_m2": report["reconstruction_mse_m2"],
        "heldout_classification_accuracy": report["classification_accuracy_heldout"],
        "latent_heldout": report["latent_heldout"],
        "history": [{k: (float(f"{v:.4g}") if isinstance(v, float) else v) for k, v in h.items()} for h in history],
        "encode_time_us": report["encode_time"],
    }  # fmt: skip


def train_encoder(recipe: EncoderRecipe, out: Path, command: str = "", progress: bool = True) -> dict[str, Any]:
    """Build the footprint datasets (training and held-out seeds, both inside terrains.TRAINING_SEEDS;
    offroad_sim.terrain_code.data), train the SWAE and write out/swae.npz and out/model_card.json (replacing
    them); returns the card. `command` is recorded in both."""
    import torch

    from offroad_sim.terrain_code.baselines import pca_fit, pca_reconstruct
    from offroad_sim.terrain_code.data import get_dataset
    from offroad_sim.terrain_code.evaluation import evaluate, per_kind_mse
    from offroad_sim.terrain_code.training import train_swae
    from offroad_sim.terrain_code.weights import save_weights

    r, config, commit = recipe, recipe.network(), git_commit()  # the commit this run uses, not the tree at its end
    torch.set_num_threads(r.threads)
    started = time.time()
    train = get_dataset("train", r.train_seeds, r.poses, r.data_cache, progress=True)
    val = get_dataset("validation", r.val_seeds, r.poses, r.data_cache, progress=True)
    mean, comp = pca_fit(train.patches)
    pca_mse = per_kind_mse(val, pca_reconstruct(val.patches, mean, comp))
    print("held-out PCA-16 MSE (m^2): " + " ".join(f"{k} {v:.3e}" for k, v in pca_mse.items()), flush=True)
    net, history = train_swae(train.patches, config, epochs=r.epochs, batch_size=r.batch_size, lr=r.lr, lam=r.lam,
                              n_projections=r.projections, l1_weight=r.l1_weight, roughness_weight=r.roughness_weight,
                              seed=r.seed, progress=progress, callback=heldout_monitor(val, pca_mse),
                              labels=train.labels if r.balance_kinds else None, balance_power=r.balance_power,
                              decoder_epochs=r.decoder_epochs, decoder_lr=r.decoder_lr)  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    weights_path = out / "swae.npz"
    save_weights(out / "swae.npz.tmp", net, {"command": command, "seed": r.seed, "git_commit": commit})
    os.replace(out / "swae.npz.tmp", weights_path)
    report = evaluate(str(weights_path), train, val)
    provenance = {"command": command, "git_commit": commit, "weights_file": weights_path.name,
                  "weights_sha256": hashlib.sha256(weights_path.read_bytes()).hexdigest(),
                  "weights_bytes": weights_path.stat().st_size}  # fmt: skip
    card = model_card(r, net, (train, val), report, history, provenance)
    card["train_seconds"] = round(time.time() - started, 1)
    (out / "model_card.json.tmp").write_text(json.dumps(card, indent=2) + "\n")
    os.replace(out / "model_card.json.tmp", out / "model_card.json")
    return card


def train_summary(card: dict[str, Any], out: Path) -> dict[str, Any]:
    """What `python -m offroad_sim.encoder train` prints of a run written to `out` with model card `card`."""
    return {"weights": str(out / "swae.npz"), "model_card": str(out / "model_card.json"),
            "reconstruction_mse_m2": card["heldout_reconstruction_mse_m2"],
            "classification_accuracy_heldout": card["heldout_classification_accuracy"]}  # fmt: skip


def evaluate_encoder(weights: Path, sizes: tuple[int, int, int] = (800, 50, 100), cache: str = str(DEFAULT_CACHE),
                     knn_k: int = 5, png: str | None = None, progress: bool = True) -> dict[str, Any]:  # fmt: skip
    """`python -m offroad_sim.encoder evaluate`: the held-out report of the SWAE weights file `weights` on
    datasets of `sizes` (training seeds, held-out seeds, poses per terrain): reconstruction MSE per kind of the
    SWAE and of PCA-16 fit on the same training patches, latent statistics, encode time per patch, and k-NN
    (`knn_k` neighbours) / logistic-regression terrain-kind accuracy of the code; with `png`, also the figure."""
    from offroad_sim.terrain_code.data import get_dataset
    from offroad_sim.terrain_code.evaluation import evaluate, write_png

    train_seeds, val_seeds, poses = sizes
    train = get_dataset("train", train_seeds, poses, cache, progress)
    val = get_dataset("validation", val_seeds, poses, cache, progress)
    report = evaluate(str(weights), train, val, knn_k)
    if png:
        write_png(str(weights), val, png)
        report["png"] = png
    return report


def report_text(report: dict[str, Any]) -> str:
    """The tables of an `evaluate_encoder` report: reconstruction MSE per kind, kind accuracy, encode time."""
    mse = report["reconstruction_mse_m2"]
    lines = [f"held-out reconstruction MSE (m^2), {report['data']['heldout_patches']} patches",
             f"{'kind':10s} {'SWAE':>10s} {'PCA-16':>10s}"]  # fmt: skip
    lines += [f"{k:10s} {mse['swae'][k]:10.3e} {mse['pca16'][k]:10.3e}" for k in mse["swae"]]
    accuracy = report["classification_accuracy_heldout"]
    lines += [f"kind accuracy {name}: {acc['overall']:.3f}" for name, acc in accuracy.items()]
    return "\n".join([*lines, f"encode time: {report['encode_time']}"])
