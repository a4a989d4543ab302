"""Encoder datasets (training seeds only, deterministic) and the command line `python -m offroad_sim.encoder`."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offroad_sim.cli.encoder import build_parser
from offroad_sim.terrain_code.data import KINDS, VALIDATION_SEED_START, build_dataset, split_seeds
from offroad_sim.terrain_code.inference import SWAEEncoder
from offroad_sim.terrain_code.weights import SHIPPED_DIR

REPO = Path(__file__).resolve().parents[3]


def test_dataset_uses_training_seeds_only_and_is_deterministic():
    train, val = split_seeds("train", 2), split_seeds("validation", 1)
    assert set(train).isdisjoint(val) and val.start == VALIDATION_SEED_START
    with pytest.raises(ValueError, match="TRAINING_SEEDS"):
        build_dataset(range(1_000_000, 1_000_001), 2)
    a = build_dataset(range(0, 1), 3)
    b = build_dataset(range(0, 1), 3)
    assert a.patches.shape == (3 * len(KINDS), 32, 32) and sorted(set(a.labels.tolist())) == list(range(len(KINDS)))
    np.testing.assert_array_equal(a.patches, b.patches)
    assert np.abs(a.patches).max() < 1.5


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "offroad_sim.encoder", *args], capture_output=True, text=True, cwd=REPO, timeout=120
    )


def test_cli_bad_arguments_exit_2_with_one_line():
    for args in (("train", "--epochs", "0"), ("train", "--lam", "-1"), ("frobnicate",), ()):
        result = _cli(*args)
        assert result.returncode == 2, args
        assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith("error:"), result.stderr


def test_cli_train_refuses_to_overwrite(tmp_path):
    (tmp_path / "swae.npz").write_bytes(b"x")
    result = _cli("train", "--out", str(tmp_path))
    assert result.returncode == 2 and "--force" in result.stderr and len(result.stderr.splitlines()) == 1
    assert (tmp_path / "swae.npz").read_bytes() == b"x"


def test_cli_evaluate_missing_weights_names_file(tmp_path):
    result = _cli("evaluate", "--weights", str(tmp_path / "absent.npz"), "--json")
    assert result.returncode == 2 and "absent.npz" in result.stderr


def test_cli_train_defaults_are_the_shipped_recipe():
    import json

    card = json.loads((SHIPPED_DIR / "model_card.json").read_text())
    args = build_parser().parse_args(["train"])
    assert args.seed == card["seed"] and args.lam == card["lambda"] and args.projections == card["K_projections"]
    assert args.roughness_weight == card["roughness_weight"] and args.balance_power == card["balance_power"]
    assert args.roughness_blocks == card["architecture"]["roughness_blocks"]
    assert args.roughness_range == card["architecture"]["roughness_range"]
    opt = card["optimiser"]
    assert (args.epochs, args.decoder_epochs, args.lr, args.decoder_lr, args.batch_size) == (
        opt["epochs"],
        opt["decoder_epochs"],
        opt["lr"],
        opt["decoder_lr"],
        opt["batch_size"],
    )
    assert card["data"]["train_patches"] == 3 * args.train_seeds * args.poses
    assert args.l1_weight == card["l1_weight"] and not args.no_balance_kinds


def test_cli_train_end_to_end_on_a_tiny_dataset(tmp_path):
    import json

    out = tmp_path / "w"
    result = _cli(
        "train",
        "--out",
        str(out),
        "--data-cache",
        str(tmp_path / "cache"),
        "--train-seeds",
        "2",
        "--val-seeds",
        "1",
        "--poses",
        "4",
        "--epochs",
        "1",
        "--decoder-epochs",
        "1",
        "--batch-size",
        "8",
        "--no-progress",
    )
    assert result.returncode == 0, result.stderr[-2000:]
    card = json.loads((out / "model_card.json").read_text())
    assert [h["phase"] for h in card["history"]] == ["joint", "decoder"]
    assert card["data"]["train_patches"] == len(KINDS) * 2 * 4 and card["data"]["heldout_patches"] == len(KINDS) * 1 * 4
    assert card["git_commit"] and set(card["versions"]) >= {"torch", "numpy", "mujoco"}
    assert card["weights_sha256"] == hashlib.sha256((out / "swae.npz").read_bytes()).hexdigest()
    assert set(card["heldout_reconstruction_mse_m2"]["swae"]) == set(KINDS)
    SWAEEncoder.from_file(out / "swae.npz")  # the written weights load
