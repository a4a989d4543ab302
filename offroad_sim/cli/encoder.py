"""Command line of the SWAE terrain encoder: `python -m offroad_sim.encoder {train,evaluate}`.

    python -m offroad_sim.encoder train [--out policies/swae] [--force] [--seed 0] ...   (defaults: the shipped recipe)
    python -m offroad_sim.encoder evaluate [--weights policies/swae/swae.npz] [--json] [--png FILE [--force]]

`train` builds the footprint datasets (training seeds and the encoder's held-out seeds, both inside
terrains.TRAINING_SEEDS; see offroad_sim.terrain_code.data), trains the SWAE, and writes `<out>/swae.npz` and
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
import time
from typing import Any

from offroad_sim.terrain_code.baselines import pca_fit, pca_reconstruct
from offroad_sim.terrain_code.data import DEFAULT_CACHE, VALIDATION_SEED_START, get_dataset
from offroad_sim.terrain_code.evaluation import evaluate, per_kind_mse, write_png
from offroad_sim.terrain_code.network import SWAEConfig, reconstruct
from offroad_sim.terrain_code.training import train_swae
from offroad_sim.terrain_code.weights import SHIPPED_DIR, SHIPPED_WEIGHTS, SWAEWeightsError, load_weights, save_weights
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
    t.add_argument("--out", default=str(SHIPPED_DIR), help="output folder (swae.npz, model_card.json)")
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
    e.add_argument("--weights", default=str(SHIPPED_WEIGHTS), help="weights file (.npz)")
    _add_data_args(e)
    e.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    e.add_argument("--png", default=None, help="also write a patch / reconstruction figure to this PNG")
    e.add_argument("--force", action="store_true", help="overwrite an existing --png file")
    e.add_argument("--knn-k", type=positive_int, default=5, help="neighbours of the k-NN classifier")
    return parser


def _config(args: argparse.Namespace) -> SWAEConfig:
    """The architecture from the command line; a bad combination is a usage error (exit 2)."""
    if args.roughness_range is not None and not args.roughness_range[0] < args.roughness_range[1]:
        low, high = args.roughness_range
        raise UsageError(f"--roughness-range {low:g} {high:g}: LOW must be below HIGH")
    try:
        return SWAEConfig(roughness_blocks=args.roughness_blocks, roughness_range=args.roughness_range)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _check_cache(cache: str) -> None:
    """--data-cache ('' = no cache) must be a folder that exists or can be made; creates nothing."""
    if cache:
        check_output_dir(cache, "--data-cache", force=True)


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
    mean, comp = pca_fit(train.patches)
    pca_mse = per_kind_mse(val, pca_reconstruct(val.patches, mean, comp))
    print("held-out PCA-16 MSE (m^2): " + " ".join(f"{k} {v:.3e}" for k, v in pca_mse.items()), flush=True)

    def heldout(epoch: int, terms: dict[str, float], net: Any) -> dict[str, float]:
        # Monitoring only (printed and logged in the model card's history): nothing is selected on it.
        _, recon = reconstruct(net, val.patches)
        mse = per_kind_mse(val, recon)
        line = " ".join(f"{k} {v:.3e} ({'<' if v < pca_mse[k] else '>='} PCA)" for k, v in mse.items())
        sw = f" sw {terms['sw']:.4f}" if "sw" in terms else ""
        print(f"epoch {epoch} ({terms['phase']}): train mse {terms['mse']:.5f}{sw} | held-out MSE {line}", flush=True)
        return {f"heldout_mse_{k}": v for k, v in mse.items()}

    net, history = train_swae(train.patches, config,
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
    save_weights(tmp_weights, net, {"command": command, "seed": args.seed, "git_commit": commit})
    os.replace(tmp_weights, weights_path)
    report = evaluate(str(weights_path), train, val)
    card = {
        "model": "SWAE terrain encoder (Kolouri et al. 2018), offroad_sim.terrain_code",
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
        load_weights(args.weights)
    except SWAEWeightsError as exc:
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
