"""Numpy SWAE encoder: shapes and range, numpy == torch, weight files, fingerprint, shipped weights."""

from __future__ import annotations

import hashlib
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offroad_sim.footprint import FOOTPRINT
from offroad_sim.terrain_code.base import CODE_DIM, TerrainEncoder
from offroad_sim.terrain_code.inference import SWAEEncoder, load_shipped_encoder
from offroad_sim.terrain_code.network import SWAEConfig
from offroad_sim.terrain_code.torch_model import build_net, reconstruct
from offroad_sim.terrain_code.weights import (
    SHIPPED_DIR,
    SHIPPED_WEIGHTS,
    TRAINING_ONLY_PREFIXES,
    SWAEWeightsError,
    expected_shapes,
    load_net,
    load_weights,
    save_weights,
)

REPO = Path(__file__).resolve().parents[3]


def test_encoder_output_shape_range_and_protocol(random_weights, patches):
    encoder = SWAEEncoder.from_file(random_weights)
    assert isinstance(encoder, TerrainEncoder) and encoder.layout == FOOTPRINT
    codes = encoder.encode(patches)
    assert codes.shape == (len(patches), CODE_DIM) and codes.dtype == np.float32
    assert np.all(np.abs(codes) <= 1)
    extreme = encoder.encode(np.full((2, 32, 32), 50.0, dtype=np.float32) * np.array([1, -1])[:, None, None])
    assert np.all(np.isfinite(extreme)) and np.all(np.abs(extreme) <= 1)
    assert encoder.encode(patches[:1]).shape == (1, CODE_DIM)
    with pytest.raises(ValueError, match="expected"):
        encoder.encode(patches[:, :16])


def test_numpy_inference_equals_torch(random_weights, patches):
    net = load_net(random_weights)
    torch_codes, _ = reconstruct(net, patches)
    np_codes = SWAEEncoder.from_file(random_weights).encode(patches)
    np.testing.assert_allclose(np_codes, torch_codes, atol=2e-5, rtol=0)
    # Single patches (the env's path) agree with the batch.
    for i in (0, 13):
        np.testing.assert_allclose(
            SWAEEncoder.from_file(random_weights).encode(patches[i : i + 1])[0], np_codes[i], atol=1e-5
        )


def test_save_load_round_trip(tmp_path, patches):
    net = build_net(seed=3)
    path = tmp_path / "w.npz"
    save_weights(path, net, {"command": "test"})
    config, state, meta = load_weights(path)
    assert config == net.config and meta == {"command": "test"}
    for name, tensor in net.state_dict().items():
        np.testing.assert_array_equal(state[name], tensor.numpy())
    again = load_net(path)
    a, ra = reconstruct(net, patches)
    b, rb = reconstruct(again, patches)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)


@pytest.mark.parametrize(
    "config", [SWAEConfig(), SWAEConfig(res_channels=(4, 8), roughness_blocks=1, texture_features=False)]
)
def test_expected_shapes_are_those_of_the_torch_model(config):
    """The torch-free shape check of `load_weights` describes exactly the torch model's state dict."""
    state = build_net(config).state_dict()
    assert expected_shapes(config) == {name: tuple(tensor.shape) for name, tensor in state.items()}


def test_inference_modules_never_import_torch():
    code = (
        "import sys; import offroad_sim.terrain_code.inference, offroad_sim.terrain_code; "
        "assert 'torch' not in sys.modules, 'torch imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)


def test_encoder_pickles(random_weights, patches):
    encoder = SWAEEncoder.from_file(random_weights)
    clone = pickle.loads(pickle.dumps(encoder))
    np.testing.assert_array_equal(clone.encode(patches), encoder.encode(patches))


def test_missing_weights_error_names_the_file(tmp_path):
    path = tmp_path / "nope.npz"
    with pytest.raises(SWAEWeightsError, match="not found.*nope.npz"):
        SWAEEncoder.from_file(path)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "wrong_shapes", "no_header"])
def test_corrupted_weights_error_names_the_file(tmp_path, random_weights, damage):
    path = tmp_path / f"{damage}.npz"
    if damage == "garbage":
        path.write_bytes(b"this is not a weights file")
    elif damage == "truncated":
        data = random_weights.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "wrong_shapes":
        save_weights(path, build_net(SWAEConfig(res_channels=(4, 8))))
        config, state, _ = load_weights(path)
        header = np.load(random_weights)["header"]  # claims the default channels
        np.savez(path, header=header, **{f"state/{k}": v for k, v in state.items()})
    else:
        np.savez(path, something=np.zeros(3))
    with pytest.raises(SWAEWeightsError, match=str(path).replace(".", r"\.")):
        SWAEEncoder.from_file(path)


# ---------------------------------------------------------------------------------------------- shipped
def test_shipped_weights_load_encode_deterministically_and_are_small(patches, tmp_path):
    assert SHIPPED_WEIGHTS.is_file(), "policies/swae/swae.npz is missing"
    assert SHIPPED_WEIGHTS.stat().st_size < 2_000_000
    a = load_shipped_encoder().encode(patches)
    b = load_shipped_encoder().encode(patches)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (len(patches), CODE_DIM) and np.all(np.abs(a) <= 1)
    assert np.abs(a).max() > 0.1  # trained, not a collapsed code
    # Same codes in a fresh process (no torch import there: the inference path is numpy only).
    script = (
        "import hashlib, sys, numpy as np; from offroad_sim.terrain_code import load_shipped_encoder; "
        "p = np.load(sys.argv[1]); c = load_shipped_encoder().encode(p); "
        "print(hashlib.sha256(c.tobytes()).hexdigest(), 'torch' in sys.modules)"
    )
    tmp = tmp_path / "patches.npy"
    np.save(tmp, patches)
    out = subprocess.run(
        [sys.executable, "-c", script, str(tmp)], capture_output=True, text=True, check=True, cwd=REPO
    ).stdout.split()
    assert out == [hashlib.sha256(a.tobytes()).hexdigest(), "False"]


def test_shipped_model_card_describes_the_weights():
    import json

    card = json.loads((SHIPPED_DIR / "model_card.json").read_text())
    for key in (
        "command",
        "seed",
        "data",
        "heldout_reconstruction_mse_m2",
        "prior",
        "lambda",
        "K_projections",
        "versions",
        "git_commit",
    ):
        assert key in card, key
    assert card["weights_sha256"] == hashlib.sha256(SHIPPED_WEIGHTS.read_bytes()).hexdigest()
    assert set(card["versions"]) >= {"torch", "numpy", "mujoco"}


def test_fingerprint_follows_the_codes_not_the_training_only_parts(random_weights):
    config, state, _ = load_weights(random_weights)
    base = SWAEEncoder(config, state).fingerprint
    refit = {k: (v + 1 if k.startswith(TRAINING_ONLY_PREFIXES) else v) for k, v in state.items()}
    assert SWAEEncoder(config, refit).fingerprint == base
    moved = dict(state, **{"res_fc.bias": state["res_fc.bias"] + 1e-3})
    assert SWAEEncoder(config, moved).fingerprint != base
