"""Command line of the SWAE terrain encoder: `python -m offroad_sim.encoder {train,evaluate}`.

    python -m offroad_sim.encoder train [--out policies/swae] [--force] [--seed 0] ...   (defaults: the shipped recipe)
    python -m offroad_sim.encoder evaluate [--weights policies/swae/swae.npz] [--json] [--png FILE [--force]]

`train` builds the footprint datasets (training seeds and the encoder's held-out seeds, both inside
terrains.TRAINING_SEEDS; see offroad_sim.encoder_data), trains the SWAE, and writes `<out>/swae.npz` and
`<out>/model_card.json`; it refuses to overwrite either unless --force. `evaluate` prints per-kind
held-out reconstruction MSE of the SWAE and of a PCA-16 baseline fit on the same training patches, latent
statistics, encode time per patch, and k-NN / logistic-regression terrain-kind accuracy from the 16-d code.
Every argument (numbers, paths) is checked before any work starts: bad input prints one line `error: ...`
on stderr and exits with status 2; existing outputs are kept unless --force.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shlex
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from offroad_sim import swae
from offroad_sim.constants import REPO_DIR
from offroad_sim.encoder_data import (
    VALIDATION_SEED_START,
    FootprintDataset,
    build_dataset,
    generator_fingerprint,
    split_seeds,
)
from runkit.cli import (
    ArgumentParser,
    check_input_file,
    check_output_dir,
    check_output_file,
    finite_float,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
)
from runkit.errors import UsageError, fail
from runkit.provenance import git_commit, versions

DEFAULT_CACHE = REPO_DIR / "runs" / "swae_data"


def _add_data_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--train-seeds", type=positive_int, default=800,
                   help="training terrains per kind (seeds 0..N-1)")
    p.add_argument("--val-seeds", type=positive_int, default=50,
                   help=f"held-out terrains per kind (seeds {VALIDATION_SEED_START}..)")
    p.add_argument("--poses", type=positive_int, default=100, help="footprints per terrain")
    p.add_argument("--data-cache", default=str(DEFAULT_CACHE),
                   help="folder caching built datasets ('' disables the cache)")


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.encoder", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train the SWAE and write weights + model card")
    t.add_argument("--out", default=str(swae.SHIPPED_DIR), help="output folder (swae.npz, model_card.json)")
    t.add_argument("--force", action="store_true", help="overwrite existing outputs")
    _add_data_args(t)
    t.add_argument("--epochs", type=positive_int, default=5,
                   help="joint passes over the training patches (full SWAE loss, encoder and decoder)")
    t.add_argument("--batch-size", type=positive_int, default=256, help="patches per step (and prior samples)")
    t.add_argument("--decoder-epochs", type=nonnegative_int, default=30,
                   help="then this many passes that refit only the decoder to the frozen encoder's codes "
                        "(the codes the env sees do not change)")
    t.add_argument("--decoder-lr", type=positive_float, default=3e-4,
                   help="Adam learning rate of the decoder-only passes (cosine decay to 5%%)")
    t.add_argument("--lr", type=positive_float, default=1e-3, help="Adam learning rate (cosine decay to 5%%)")
    t.add_argument("--lam", type=nonnegative_float, default=0.01, help="weight lambda of the SW term")
    t.add_argument("--projections", type=positive_int, default=64, help="K random 1-D projections per step")
    t.add_argument("--l1-weight", type=nonnegative_float, default=0.0, help="weight of the L1 reconstruction term")
    t.add_argument("--roughness-weight", type=nonnegative_float, default=0.001,
                   help="weight of the auxiliary block-roughness reconstruction term (0: plain SWAE)")
    t.add_argument("--seed", type=nonnegative_int, default=0,
                   help="seed of initialisation, shuffling, prior, projections")
    t.add_argument("--threads", type=positive_int, default=1, help="torch CPU threads")
    t.add_argument("--roughness-blocks", type=positive_int, default=1,
                   help="the roughness head predicts blocks x blocks block-roughness values")
    t.add_argument("--roughness-range", type=finite_float, nargs=2, default=None, metavar=("LOW", "HIGH"),
                   help="clip the roughness head's target to [LOW, HIGH] (smooth ground ~ -0.5, grass ~ 0.45, "
                        "rock ~ 1.3); default: no clipping")
    t.add_argument("--balance-power", type=nonnegative_float, default=4.0,
                   help="adaptive kind balance: weight kinds by (current MSE / PCA-16 MSE)^p each epoch (0: fixed)")
    t.add_argument("--no-balance-kinds", action="store_true",
                   help="plain MSE instead of the kind-balanced (relative to PCA-16) reconstruction loss")
    t.add_argument("--no-progress", action="store_true", help="no progress bar (per-epoch lines only)")

    e = sub.add_parser("evaluate", help="held-out reconstruction, PCA-16 baseline, latent statistics, accuracy")
    e.add_argument("--weights", default=str(swae.SHIPPED_WEIGHTS), help="weights file (.npz)")
    _add_data_args(e)
    e.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    e.add_argument("--png", default=None, help="also write a patch / reconstruction figure to this PNG")
    e.add_argument("--force", action="store_true", help="overwrite an existing --png file")
    e.add_argument("--knn-k", type=positive_int, default=5, help="neighbours of the k-NN classifier")
    return parser


def _config(args: argparse.Namespace) -> swae.SWAEConfig:
    """The architecture from the command line; a bad combination is a usage error (exit 2)."""
    if args.roughness_range is not None and not args.roughness_range[0] < args.roughness_range[1]:
        low, high = args.roughness_range
        raise UsageError(f"--roughness-range {low:g} {high:g}: LOW must be below HIGH")
    try:
        return swae.SWAEConfig(roughness_blocks=args.roughness_blocks, roughness_range=args.roughness_range)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _check_cache(cache: str) -> None:
    """--data-cache ('' = no cache) must be a folder that exists or can be made; creates nothing."""
    if cache:
        check_output_dir(cache, "--data-cache", force=True)


# ------------------------------------------------------------------------------------------ data
def get_dataset(split: str, n_seeds: int, poses: int, cache: str, progress: bool) -> FootprintDataset:
    """Build (or read from the cache) the dataset of one split. Pose seed 0 for train, 1 for validation.

    The cache file name includes `generator_fingerprint()` (terrain generator parameters + footprint layout),
    so entries built with other generator settings are never reused."""
    pose_seed = 0 if split == "train" else 1
    seeds = split_seeds(split, n_seeds)
    name = f"{split}-s{seeds.start}-n{n_seeds}-p{poses}-ps{pose_seed}-g{generator_fingerprint()}.npz"
    path = Path(cache) / name if cache else None
    if path is not None and path.is_file():
        try:
            return FootprintDataset.load(str(path))
        except Exception:  # noqa: BLE001 - a broken cache entry is rebuilt
            pass
    data = build_dataset(seeds, poses, pose_seed=pose_seed, progress=progress)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npz", delete=False) as tmp:
            np.savez(tmp, patches=data.patches, labels=data.labels, seeds=data.seeds, kinds=np.array(data.kinds))
        os.replace(tmp.name, path)
    return data


# ------------------------------------------------------------------------------------------ evaluation
def per_kind_mse(data: FootprintDataset, recon: np.ndarray) -> dict[str, float]:
    """Mean squared error (m^2) of reconstructions, per terrain kind."""
    return {k: float(((recon[data.labels == i] - data.patches[data.labels == i]) ** 2).mean())
            for i, k in enumerate(data.kinds)}


def encode_timing(encoder: swae.SWAEEncoder, patches: np.ndarray, repeats: int = 2000) -> dict[str, float]:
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
    return {"single_patch_median_us": round(float(np.median(samples)) * 1e6, 2),
            "single_patch_p90_us": round(float(np.percentile(samples, 90)) * 1e6, 2),
            "batched_256_per_patch_us": round(batched * 1e6, 2)}


def evaluate(weights: str, train: FootprintDataset, val: FootprintDataset, knn_k: int = 5) -> dict[str, Any]:
    """All evaluation figures of a weights file on the given splits (see module docstring)."""
    encoder = swae.SWAEEncoder.from_file(weights)
    net = swae.load_net(weights)
    z_val, recon_val = swae.reconstruct(net, val.patches)
    z_val_np = encoder.encode(val.patches)
    z_train = encoder.encode(train.patches)
    mean, comp = swae.pca_fit(train.patches)
    pca_val = swae.pca_reconstruct(val.patches, mean, comp)
    pca_train_codes = (train.patches.reshape(len(train), -1) - mean) @ comp.T
    pca_val_codes = (val.patches.reshape(len(val), -1) - mean) @ comp.T
    swae_mse, pca_mse = per_kind_mse(val, recon_val), per_kind_mse(val, pca_val)

    def accuracy(pred: np.ndarray) -> dict[str, float]:
        out = {"overall": float((pred == val.labels).mean())}
        out.update({k: float((pred[val.labels == i] == i).mean()) for i, k in enumerate(val.kinds)})
        return out

    return {
        "weights": str(weights),
        "data": {"train_patches": len(train), "heldout_patches": len(val), "kinds": list(val.kinds),
                 "train_seeds": [int(train.seeds.min()), int(train.seeds.max())],
                 "heldout_seeds": [int(val.seeds.min()), int(val.seeds.max())]},
        "reconstruction_mse_m2": {
            "swae": swae_mse, "pca16": pca_mse,
            "swae_beats_pca16_on_every_kind": all(swae_mse[k] < pca_mse[k] for k in val.kinds),
        },
        "classification_accuracy_heldout": {
            f"knn{knn_k}_swae": accuracy(swae.knn_predict(z_train, train.labels, z_val_np, knn_k)),
            "logreg_swae": accuracy(swae.logistic_regression_predict(z_train, train.labels, z_val_np)),
            f"knn{knn_k}_pca16": accuracy(swae.knn_predict(pca_train_codes, train.labels, pca_val_codes, knn_k)),
        },
        "latent_heldout": {
            "mean": np.round(z_val_np.mean(0), 3).tolist(), "std": np.round(z_val_np.std(0), 3).tolist(),
            "min": float(z_val_np.min()), "max": float(z_val_np.max()),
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

    net = swae.load_net(weights)
    rng = np.random.default_rng(0)
    picks = [rng.choice(np.flatnonzero(val.labels == i), per_kind, replace=False) for i in range(len(val.kinds))]
    fig, axes = plt.subplots(3 * len(val.kinds), per_kind, figsize=(2.2 * per_kind, 2.2 * 3 * len(val.kinds)))
    for i, (kind, idx) in enumerate(zip(val.kinds, picks, strict=True)):
        patches = val.patches[idx]
        _, recon = swae.reconstruct(net, patches)
        for j in range(per_kind):
            lim = max(0.05, float(np.abs(patches[j]).max()))
            for r, (img, name) in enumerate(((patches[j], "patch"), (recon[j], "SWAE"))):
                ax = axes[3 * i + r, j]
                ax.imshow(img, cmap="terrain", vmin=-lim, vmax=lim)
                ax.set_xticks([]), ax.set_yticks([])
                ax.set_title(f"{kind} {name}" + (f" mse {((img - patches[j]) ** 2).mean():.1e}" if r else ""),
                             fontsize=7)
            ax = axes[3 * i + 2, j]
            ax.imshow(recon[j] - patches[j], cmap="coolwarm", vmin=-0.05, vmax=0.05)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_title(f"{kind} error (+-5 cm)", fontsize=7)
    fig.suptitle("Held-out footprints (32 x 32, 0.1 m; top = ahead) vs SWAE reconstructions; colour range per "
                 "patch +-max|h|", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


# ------------------------------------------------------------------------------------------ commands
def cmd_train(args: argparse.Namespace, argv: list[str]) -> int:
    config = _config(args)
    out = check_output_dir(args.out, "--out", force=True)  # a file there or an unwritable place: refused
    weights_path, card_path = out / "swae.npz", out / "model_card.json"
    for path in (weights_path, card_path):
        check_output_file(path, "--out", args.force)
    _check_cache(args.data_cache)
    import torch  # after the checks: a bad argument is reported without waiting for torch
    commit = git_commit()  # before training: the code this run uses, not the tree when it ends
    torch.set_num_threads(args.threads)
    started = time.time()
    train = get_dataset("train", args.train_seeds, args.poses, args.data_cache, progress=True)
    val = get_dataset("validation", args.val_seeds, args.poses, args.data_cache, progress=True)
    mean, comp = swae.pca_fit(train.patches)
    pca_mse = per_kind_mse(val, swae.pca_reconstruct(val.patches, mean, comp))
    print("held-out PCA-16 MSE (m^2): " + " ".join(f"{k} {v:.3e}" for k, v in pca_mse.items()), flush=True)

    def heldout(epoch: int, terms: dict[str, float], net: Any) -> dict[str, float]:
        # Monitoring only (printed and logged in the model card's history): nothing is selected on it.
        _, recon = swae.reconstruct(net, val.patches)
        mse = per_kind_mse(val, recon)
        line = " ".join(f"{k} {v:.3e} ({'<' if v < pca_mse[k] else '>='} PCA)" for k, v in mse.items())
        sw = f" sw {terms['sw']:.4f}" if "sw" in terms else ""
        print(f"epoch {epoch} ({terms['phase']}): train mse {terms['mse']:.5f}{sw} | held-out MSE {line}", flush=True)
        return {f"heldout_mse_{k}": v for k, v in mse.items()}

    net, history = swae.train_swae(train.patches, config,
                                   epochs=args.epochs, batch_size=args.batch_size, lr=args.lr,
                                   lam=args.lam, n_projections=args.projections, l1_weight=args.l1_weight,
                                   roughness_weight=args.roughness_weight, seed=args.seed,
                                   progress=not args.no_progress, callback=heldout,
                                   labels=None if args.no_balance_kinds else train.labels,
                                   balance_power=args.balance_power, decoder_epochs=args.decoder_epochs,
                                   decoder_lr=args.decoder_lr)
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m offroad_sim.encoder " + " ".join(shlex.quote(a) for a in argv)
    tmp_weights = out / "swae.npz.tmp"
    swae.save_weights(tmp_weights, net, {"command": command, "seed": args.seed, "git_commit": commit})
    os.replace(tmp_weights, weights_path)
    report = evaluate(str(weights_path), train, val)
    card = {
        "model": "SWAE terrain encoder (Kolouri et al. 2018), offroad_sim.swae",
        "command": command,
        "seed": args.seed,
        "git_commit": commit,
        "versions": versions(),
        "weights_file": weights_path.name,
        "weights_sha256": hashlib.sha256(weights_path.read_bytes()).hexdigest(),
        "weights_bytes": weights_path.stat().st_size,
        "architecture": net.config.to_dict() | {
            "encoder": ("z = tanh(a * V (x - mu) / s + r(x) + W_t t(x)); PCA-16 (mu, V, s: frozen, fit on the "
                        "training patches), gain a (trained, init 0.851), r = conv4x4/4(1->16) relu conv2x2/2(16->32) "
                        "relu linear(512->16, zero-init), t = 4 fixed quadrant texture features, "
                        "W_t (16x4, zero-init)"),
            "decoder": "x_hat = mu + V^T (s * atanh(clip(z)) / a) + h(z), h = MLP 16->256->256->1024 (relu, "
                       "last layer zero-initialised)",
            "init": "decode(encode(x)) == PCA-16 reconstruction at initialisation"},
        "input_scale_m": net.config.input_scale,
        "code_range": "[-1, 1] (tanh output)",
        "prior": "uniform on [-1, 1]^16",
        "lambda": args.lam,
        "K_projections": args.projections,
        "l1_weight": args.l1_weight,
        "roughness_weight": args.roughness_weight,
        "reconstruction_loss": ("plain MSE" if args.no_balance_kinds else
                                "kind-balanced MSE: patch MSE / PCA-16 training MSE of its kind, mean-1 weights"
                                + (f", times (current kind MSE / PCA-16 MSE)^{args.balance_power:g} per epoch"
                                   if args.balance_power > 0 else "")),
        "balance_power": args.balance_power,
        "optimiser": {"name": "Adam", "lr": args.lr, "schedule": "cosine to 5%", "epochs": args.epochs,
                      "decoder_epochs": args.decoder_epochs, "decoder_lr": args.decoder_lr,
                      "batch_size": args.batch_size,
                      "decoder_phase": "encoder frozen, decoder MLP h refit (reconstruction loss only, fresh Adam)"},
        "data": {"train_patches": len(train), "heldout_patches": len(val), "kinds": list(train.kinds),
                 "train_seeds": f"{int(train.seeds.min())}..{int(train.seeds.max())} per kind",
                 "heldout_seeds": f"{int(val.seeds.min())}..{int(val.seeds.max())} per kind",
                 "poses_per_terrain": args.poses, "seed_pool": "terrains.TRAINING_SEEDS only"},
        "heldout_reconstruction_mse_m2": report["reconstruction_mse_m2"],
        "heldout_classification_accuracy": report["classification_accuracy_heldout"],
        "latent_heldout": report["latent_heldout"],
        "history": [{k: (float(f"{v:.4g}") if isinstance(v, float) else v) for k, v in h.items()} for h in history],
        "encode_time_us": report["encode_time"],
        "train_seconds": round(time.time() - started, 1),
    }
    tmp_card = out / "model_card.json.tmp"
    tmp_card.write_text(json.dumps(card, indent=2) + "\n")
    os.replace(tmp_card, card_path)
    print(json.dumps({"weights": str(weights_path), "model_card": str(card_path),
                      "reconstruction_mse_m2": report["reconstruction_mse_m2"],
                      "classification_accuracy_heldout": report["classification_accuracy_heldout"]}, indent=2))
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    check_input_file(args.weights, "--weights")
    if args.png:
        check_output_file(args.png, "--png", args.force, suffixes=(".png",))
    _check_cache(args.data_cache)
    try:
        swae.load_weights(args.weights)
    except swae.SWAEWeightsError as exc:
        raise UsageError(str(exc)) from None
    progress = not args.json
    train = get_dataset("train", args.train_seeds, args.poses, args.data_cache, progress)
    val = get_dataset("validation", args.val_seeds, args.poses, args.data_cache, progress)
    report = evaluate(args.weights, train, val, args.knn_k)
    if args.png:
        write_png(args.weights, val, args.png)
        report["png"] = args.png
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"held-out reconstruction MSE (m^2), {report['data']['heldout_patches']} patches")
    print(f"{'kind':10s} {'SWAE':>10s} {'PCA-16':>10s}")
    for k in val.kinds:
        mse = report["reconstruction_mse_m2"]
        print(f"{k:10s} {mse['swae'][k]:10.3e} {mse['pca16'][k]:10.3e}")
    for name, acc in report["classification_accuracy_heldout"].items():
        print(f"kind accuracy {name}: {acc['overall']:.3f}")
    print(f"encode time: {report['encode_time']}")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        return cmd_train(args, argv) if args.command == "train" else cmd_evaluate(args)
    except UsageError as err:
        fail(str(err))
