"""Command line of the SWAE terrain encoder: `python -m offroad_sim.encoder {train,evaluate}`.

    python -m offroad_sim.encoder train [--out policies/swae] [--force] [--seed 0] ...   (defaults: the shipped recipe)
    python -m offroad_sim.encoder evaluate [--weights policies/swae/swae.npz] [--json] [--png FILE [--force]]

`train` builds the footprint datasets, trains the SWAE and writes <out>/swae.npz and <out>/model_card.json
(offroad_sim.terrain_code.recipe.train_encoder). `evaluate` prints the held-out reconstruction MSE per kind of
the SWAE and of a PCA-16 baseline, latent statistics, encode time and the terrain-kind accuracy of the 16-d
code (offroad_sim.terrain_code.recipe.evaluate_encoder).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shlex
import sys
from pathlib import Path

from offroad_sim.terrain_code.data import VALIDATION_SEED_START
from offroad_sim.terrain_code.recipe import EncoderRecipe, evaluate_encoder, report_text, train_encoder, train_summary
from offroad_sim.terrain_code.weights import SHIPPED_DIR, SHIPPED_WEIGHTS, SWAEWeightsError, load_weights
from runkit.cli import (
    ArgumentParser,
    add_field_flags,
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

_DATA_FLAGS = (  # (flag, type, help) of both commands; the default is the EncoderRecipe field of the same name
    ("--train-seeds", positive_int, "training terrains per kind (seeds 0..N-1)"),
    ("--val-seeds", positive_int, f"held-out terrains per kind (seeds {VALIDATION_SEED_START}..)"),
    ("--poses", positive_int, "footprints per terrain"),
)
_TRAIN_FLAGS = (  # (flag, type, help) of train, defaults as in _DATA_FLAGS
    ("--epochs", positive_int, "joint passes over the training patches (full SWAE loss, encoder and decoder)"),
    ("--batch-size", positive_int, "patches per step (and prior samples)"),
    ("--decoder-epochs", nonnegative_int, "then passes refitting only the decoder (the env's codes do not change)"),
    ("--decoder-lr", positive_float, "Adam learning rate of the decoder-only passes (cosine decay to 5%%)"),
    ("--lr", positive_float, "Adam learning rate (cosine decay to 5%%)"),
    ("--lam", nonnegative_float, "weight lambda of the SW term"),
    ("--projections", positive_int, "K random 1-D projections per step"),
    ("--l1-weight", nonnegative_float, "weight of the L1 reconstruction term"),
    ("--roughness-weight", nonnegative_float, "weight of the auxiliary block-roughness term (0: plain SWAE)"),
    ("--seed", nonnegative_int, "seed of initialisation, shuffling, prior, projections"),
    ("--threads", positive_int, "torch CPU threads"),
    ("--roughness-blocks", positive_int, "the roughness head predicts blocks x blocks block-roughness values"),
    ("--balance-power", nonnegative_float, "weight kinds by (current MSE / PCA-16 MSE)^p each epoch (0: fixed)"),
)


def _add_data_flags(parser: ArgumentParser) -> None:
    """The dataset flags of both commands (_DATA_FLAGS and --data-cache)."""
    add_field_flags(parser, EncoderRecipe(), _DATA_FLAGS)
    parser.add_argument("--data-cache", default=Path(EncoderRecipe().data_cache),
                        help="folder caching built datasets ('' disables the cache)")  # fmt: skip
    parser.add_check(_check_cache)


def _check_cache(args: argparse.Namespace) -> None:
    """--data-cache ('' = no cache) must be a folder that exists or can be made; creates nothing."""
    if args.data_cache:
        check_output_dir(args.data_cache, "--data-cache", force=True)


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.encoder", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    t = sub.add_parser("train", help="train the SWAE and write weights + model card")
    t.add_argument("--out", type=Path, default=SHIPPED_DIR, help="output folder (swae.npz, model_card.json)")
    t.add_argument("--force", action="store_true", help="overwrite existing outputs")
    _add_data_flags(t)
    add_field_flags(t, EncoderRecipe(), _TRAIN_FLAGS)
    t.add_argument("--roughness-range", type=finite_float, nargs=2, default=None, metavar=("LOW", "HIGH"),
                   help="clip the roughness head's target to [LOW, HIGH] (smooth ground ~ -0.5, grass ~ 0.45, "
                        "rock ~ 1.3); default: no clipping")  # fmt: skip
    t.add_argument("--no-balance-kinds", action="store_true",
                   help="plain MSE instead of the kind-balanced (relative to PCA-16) reconstruction loss")  # fmt: skip
    t.add_argument("--no-progress", action="store_true", help="no progress bar (per-epoch lines only)")

    e = sub.add_parser("evaluate", help="held-out reconstruction, PCA-16 baseline, latent statistics, accuracy")
    e.add_argument("--weights", type=Path, default=SHIPPED_WEIGHTS, help="weights file (.npz)")
    _add_data_flags(e)
    e.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    e.add_argument("--png", default=None, help="also write a patch / reconstruction figure to this PNG")
    e.add_argument("--force", action="store_true", help="overwrite an existing --png file")
    e.add_argument("--knn-k", type=positive_int, default=5, help="neighbours of the k-NN classifier")
    return parser


def recipe_from_args(args: argparse.Namespace) -> EncoderRecipe:
    """The recipe of the command line; a bad combination is a usage error (exit 2)."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(EncoderRecipe) if hasattr(args, f.name)}
    range_ = None if args.roughness_range is None else tuple(args.roughness_range)
    recipe = EncoderRecipe(**{**values, "roughness_range": range_, "balance_kinds": not args.no_balance_kinds})
    try:
        recipe.network()
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    return recipe


def cmd_train(args: argparse.Namespace, argv: list[str]) -> None:
    recipe = recipe_from_args(args)
    out = check_output_dir(args.out, "--out", force=True)  # a file there or an unwritable place: refused
    for path in (out / "swae.npz", out / "model_card.json"):
        check_output_file(path, "--out", args.force)
    command = "python -m offroad_sim.encoder " + shlex.join(argv)
    card = train_encoder(recipe, out, command, progress=not args.no_progress)
    print(json.dumps(train_summary(card, out), indent=2))


def cmd_evaluate(args: argparse.Namespace) -> None:
    check_input_file(args.weights, "--weights")
    if args.png:
        check_output_file(args.png, "--png", args.force, suffixes=(".png",))
    try:
        load_weights(args.weights)
    except SWAEWeightsError as exc:
        raise UsageError(str(exc)) from None
    report = evaluate_encoder(args.weights, (args.train_seeds, args.val_seeds, args.poses), args.data_cache,
                              args.knn_k, args.png, progress=not args.json)  # fmt: skip
    print(json.dumps(report) if args.json else report_text(report))


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        cmd_train(args, argv) if args.command == "train" else cmd_evaluate(args)
    except UsageError as err:
        fail(str(err))
