"""SWAE terrain encoder: loss terms, shapes and range, weight files, numpy == torch, shipped weights."""

from __future__ import annotations

import hashlib
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from offroad_sim import swae
from offroad_sim.encoder import CODE_DIM, TerrainEncoder
from offroad_sim.encoder_data import VALIDATION_SEED_START, build_dataset, split_seeds
from offroad_sim.footprint import FOOTPRINT

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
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


def _randomised_net(patches: np.ndarray, seed: int = 7):
    """A net with PCA fit on `patches` and random (non-zero) residual output layers, so that every branch of
    the encoder and decoder contributes (at initialisation the residual outputs are exactly zero)."""
    net = swae.build_net(seed=seed, patches=patches)
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for layer, std in ((net.res_fc, 0.05), (net.decoder_mlp[4], 0.02), (net.res_texture, 0.05)):
            layer.weight.normal_(0, std, generator=gen)
            if layer.bias is not None:
                layer.bias.normal_(0, std, generator=gen)
        net.gain.mul_(1 + 0.1 * torch.randn(net.gain.shape, generator=gen))
    return net


@pytest.fixture(scope="module")
def random_weights(tmp_path_factory, patches) -> Path:
    path = tmp_path_factory.mktemp("w") / "random.npz"
    swae.save_weights(path, _randomised_net(patches), {"note": "untrained"})
    return path


# ---------------------------------------------------------------------------------------------- loss terms
def test_sliced_wasserstein_is_near_zero_for_prior_samples_and_grows_with_shift():
    gen = torch.Generator().manual_seed(0)
    a, b = swae.sample_prior(4096, CODE_DIM, gen), swae.sample_prior(4096, CODE_DIM, gen)
    directions = swae.random_directions(128, CODE_DIM, gen)
    same = float(swae.sliced_wasserstein(a, b, directions))
    distances = [float(swae.sliced_wasserstein(a + shift, b, directions)) for shift in (0.1, 0.3, 0.6)]
    assert same < 2e-3
    assert same < distances[0] < distances[1] < distances[2]
    # A shift s along every axis moves each unit projection by s * sum(theta): SW^2 = s^2 E[(sum theta)^2] = s^2.
    assert distances[2] == pytest.approx(0.36, rel=0.25)
    # Squeezing the codes toward 0 (collapsed latent) is also far from the prior.
    assert float(swae.sliced_wasserstein(0.2 * a, b, directions)) > 20 * same


def test_sliced_wasserstein_rejects_mismatched_sets():
    with pytest.raises(ValueError, match="same shape"):
        swae.sliced_wasserstein(torch.zeros(4, 16), torch.zeros(5, 16), torch.ones(3, 16))


def test_random_directions_are_unit_vectors():
    d = swae.random_directions(50, CODE_DIM, torch.Generator().manual_seed(1))
    assert d.shape == (50, CODE_DIM)
    torch.testing.assert_close(d.norm(dim=1), torch.ones(50))


def test_loss_terms_are_reported_and_weighted(patches):
    net = swae.build_net(seed=0)
    x = torch.from_numpy(patches) / net.config.input_scale
    rough = torch.from_numpy(swae.roughness_target(patches))
    plain, terms = swae.swae_loss(net, x, 0.0, 8, generator=torch.Generator().manual_seed(0))
    assert plain.item() == pytest.approx(terms["mse"], rel=1e-6)
    total, terms = swae.swae_loss(net, x, 2.0, 8, 0.5, torch.Generator().manual_seed(0), rough, 0.1)
    expected = terms["mse"] + 0.5 * terms["l1"] + 2.0 * terms["sw"] + 0.1 * terms["roughness"]
    assert total.item() == pytest.approx(expected, rel=1e-5)


def test_sample_weights_weight_the_reconstruction_term(patches):
    net = _randomised_net(patches)
    x = torch.from_numpy(patches) / net.config.input_scale
    weights = torch.linspace(0.5, 1.5, len(patches))
    total, terms = swae.swae_loss(net, x, 0.0, 8, generator=torch.Generator().manual_seed(0), sample_weights=weights)
    per_patch = ((net(x)[1] - x) ** 2).flatten(1).mean(1).detach()
    assert terms["wmse"] == pytest.approx(float((weights * per_patch).mean()), rel=1e-5)
    assert terms["mse"] == pytest.approx(float(per_patch.mean()), rel=1e-5)
    assert total.item() == pytest.approx(terms["wmse"], rel=1e-6)


def test_kind_balance_weights_known_answer():
    labels = np.array([0, 0, 1, 2])
    baseline = {0: 1.0, 1: 2.0, 2: 4.0}
    fixed = swae.kind_balance_weights(labels, baseline, {0: 1.0, 1: 1.0, 2: 1.0}, power=0.0)
    np.testing.assert_allclose(fixed, np.array([1, 1, 0.5, 0.25]) / 0.6875, rtol=1e-6)  # 1 / baseline, mean 1
    adaptive = swae.kind_balance_weights(labels, baseline, {0: 2.0, 1: 1.0, 2: 1.0}, power=2.0)
    np.testing.assert_allclose(adaptive, np.array([4, 4, 0.5, 0.25]) / 2.1875, rtol=1e-6)  # kind 0 is behind
    assert adaptive.mean() == pytest.approx(1.0) and adaptive.dtype == np.float32


def test_initial_net_is_the_squashed_pca_projection_and_reconstruction(patches):
    """PCA initialisation: code = tanh(0.851 * whitened PCA coefficients), decode(encode(x)) = PCA-16."""
    net = swae.build_net(seed=0, patches=patches)
    mean, comp = swae.pca_fit(patches)
    coeff = (patches.reshape(len(patches), -1) - mean) @ comp.T
    codes, recon = swae.reconstruct(net, patches)
    # Component signs are arbitrary per fit, so compare |code|.
    expected = np.tanh(swae.GAIN_INIT * coeff / coeff.std(axis=0))
    np.testing.assert_allclose(np.abs(codes), np.abs(expected), atol=1e-4)
    np.testing.assert_allclose(recon, swae.pca_reconstruct(patches, mean, comp), atol=2e-5)


def test_texture_features_torch_equals_numpy_and_orders_smooth_bumpy(patches):
    fwd, lat = np.meshgrid(FOOTPRINT.forward, FOOTPRINT.lateral, indexing="ij")
    smooth = (0.1 * fwd + 0.02 * lat**2)[None].astype(np.float32)
    bumpy = smooth + np.random.default_rng(0).normal(0, 0.01, smooth.shape).astype(np.float32)
    t_smooth, t_bumpy = swae.texture_features(smooth), swae.texture_features(bumpy)
    assert t_smooth.shape == (1, 4) and (t_bumpy > t_smooth + 0.5).all()
    net = swae.build_net(seed=0)
    torch_tex = net.texture(torch.from_numpy(patches) / net.config.input_scale).numpy()
    np.testing.assert_allclose(torch_tex, swae.texture_features(patches), atol=1e-5)


def test_roughness_target_orders_smooth_bumpy_rocky():
    fwd, lat = np.meshgrid(FOOTPRINT.forward, FOOTPRINT.lateral, indexing="ij")
    smooth = (0.1 * fwd + 0.02 * lat**2)[None]
    bumpy = smooth + np.random.default_rng(0).normal(0, 0.01, smooth.shape)
    r_smooth, r_bumpy = swae.roughness_target(smooth), swae.roughness_target(bumpy)
    assert r_smooth.shape == (1, 4)
    assert (r_bumpy > r_smooth + 1).all()
    # Clipped to a range: values inside it are unchanged, values outside saturate at its ends.
    both = np.concatenate([smooth, bumpy])
    raw, clipped = swae.roughness_target(both, 1), swae.roughness_target(both, 1, (-0.5, 0.5))
    np.testing.assert_array_equal(clipped, np.clip(raw, -0.5, 0.5))
    assert clipped.min() >= -0.5 and clipped.max() <= 0.5 and raw.min() < -0.5


def test_config_validates_the_roughness_range_and_round_trips_it():
    with pytest.raises(ValueError, match="low < high"):
        swae.SWAEConfig(roughness_range=(1.0, 0.0))
    config = swae.SWAEConfig(roughness_range=[0, 1])
    assert config.roughness_range == (0.0, 1.0)
    assert swae.SWAEConfig(**config.to_dict()) == config


@pytest.mark.parametrize("balance_power", [0.0, 4.0])
def test_short_training_improves_on_its_pca_start(patches, balance_power):
    mean, comp = swae.pca_fit(patches)
    pca_mse = float(((swae.pca_reconstruct(patches, mean, comp) - patches) ** 2).mean())
    seen = []
    labels = np.arange(len(patches)) % 2
    net, history = swae.train_swae(patches, epochs=6, batch_size=32, lr=1e-3, lam=0.0, n_projections=16,
                                   seed=0, labels=labels, balance_power=balance_power,
                                   callback=lambda e, t, n: seen.append(e) or {"extra": 1.0})
    assert len(history) == 6 and seen == list(range(1, 7)) and history[0]["extra"] == 1.0
    assert "wmse" in history[0]
    _, recon = swae.reconstruct(net, patches)
    assert float(((recon - patches) ** 2).mean()) < pca_mse
    assert not net.training


def test_decoder_phase_keeps_the_codes_and_lowers_the_reconstruction_error(patches):
    settings = dict(epochs=2, batch_size=32, lr=1e-3, lam=0.01, n_projections=16, seed=0,
                    labels=np.arange(len(patches)) % 2)
    joint, joint_history = swae.train_swae(patches, **settings)
    refit, history = swae.train_swae(patches, decoder_epochs=4, **settings)
    assert [h["phase"] for h in history] == ["joint"] * 2 + ["decoder"] * 4
    assert [h["epoch"] for h in history] == list(range(1, 7))
    assert history[:2] == joint_history  # the joint phase is the same run
    x = torch.from_numpy(patches) / joint.config.input_scale
    with torch.no_grad():
        assert torch.equal(joint.encode(x), refit.encode(x))  # what the env sees is unchanged
    for name, value in joint.state_dict().items():
        if not name.startswith("decoder_mlp."):
            assert torch.equal(value, refit.state_dict()[name]), name
    errors = [float(((swae.reconstruct(net, patches)[1] - patches) ** 2).mean()) for net in (joint, refit)]
    assert errors[1] < errors[0]

# ---------------------------------------------------------------------------------------------- encoder
def test_encoder_output_shape_range_and_protocol(random_weights, patches):
    encoder = swae.SWAEEncoder.from_file(random_weights)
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
    net = swae.load_net(random_weights)
    torch_codes, _ = swae.reconstruct(net, patches)
    np_codes = swae.SWAEEncoder.from_file(random_weights).encode(patches)
    np.testing.assert_allclose(np_codes, torch_codes, atol=2e-5, rtol=0)
    # Single patches (the env's path) agree with the batch.
    for i in (0, 13):
        np.testing.assert_allclose(swae.SWAEEncoder.from_file(random_weights).encode(patches[i:i + 1])[0],
                                   np_codes[i], atol=1e-5)


def test_save_load_round_trip(tmp_path, patches):
    net = swae.build_net(seed=3)
    path = tmp_path / "w.npz"
    swae.save_weights(path, net, {"command": "test"})
    config, state, meta = swae.load_weights(path)
    assert config == net.config and meta == {"command": "test"}
    for name, tensor in net.state_dict().items():
        np.testing.assert_array_equal(state[name], tensor.numpy())
    again = swae.load_net(path)
    a, ra = swae.reconstruct(net, patches)
    b, rb = swae.reconstruct(again, patches)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)


def test_encoder_pickles(random_weights, patches):
    encoder = swae.SWAEEncoder.from_file(random_weights)
    clone = pickle.loads(pickle.dumps(encoder))
    np.testing.assert_array_equal(clone.encode(patches), encoder.encode(patches))


def test_missing_weights_error_names_the_file(tmp_path):
    path = tmp_path / "nope.npz"
    with pytest.raises(swae.SWAEWeightsError, match="not found.*nope.npz"):
        swae.SWAEEncoder.from_file(path)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "wrong_shapes", "no_header"])
def test_corrupted_weights_error_names_the_file(tmp_path, random_weights, damage):
    path = tmp_path / f"{damage}.npz"
    if damage == "garbage":
        path.write_bytes(b"this is not a weights file")
    elif damage == "truncated":
        data = random_weights.read_bytes()
        path.write_bytes(data[: len(data) // 2])
    elif damage == "wrong_shapes":
        swae.save_weights(path, swae.build_net(swae.SWAEConfig(res_channels=(4, 8))))
        config, state, _ = swae.load_weights(path)
        header = np.load(random_weights)["header"]  # claims the default channels
        np.savez(path, header=header, **{f"state/{k}": v for k, v in state.items()})
    else:
        np.savez(path, something=np.zeros(3))
    with pytest.raises(swae.SWAEWeightsError, match=str(path).replace(".", r"\.")):
        swae.SWAEEncoder.from_file(path)


# ---------------------------------------------------------------------------------------------- shipped
def test_shipped_weights_load_encode_deterministically_and_are_small(patches, tmp_path):
    assert swae.SHIPPED_WEIGHTS.is_file(), "policies/swae/swae.npz is missing"
    assert swae.SHIPPED_WEIGHTS.stat().st_size < 2_000_000
    a = swae.load_shipped_encoder().encode(patches)
    b = swae.load_shipped_encoder().encode(patches)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (len(patches), CODE_DIM) and np.all(np.abs(a) <= 1)
    assert np.abs(a).max() > 0.1  # trained, not a collapsed code
    # Same codes in a fresh process (no torch import there: the inference path is numpy only).
    script = (
        "import hashlib, sys, numpy as np; from offroad_sim.swae import load_shipped_encoder; "
        "p = np.load(sys.argv[1]); c = load_shipped_encoder().encode(p); "
        "print(hashlib.sha256(c.tobytes()).hexdigest(), 'torch' in sys.modules)"
    )
    tmp = tmp_path / "patches.npy"
    np.save(tmp, patches)
    out = subprocess.run([sys.executable, "-c", script, str(tmp)], capture_output=True, text=True, check=True,
                         cwd=REPO).stdout.split()
    assert out == [hashlib.sha256(a.tobytes()).hexdigest(), "False"]


def test_shipped_model_card_describes_the_weights():
    import json

    card = json.loads((swae.SHIPPED_DIR / "model_card.json").read_text())
    for key in ("command", "seed", "data", "heldout_reconstruction_mse_m2", "prior", "lambda", "K_projections",
                "versions", "git_commit"):
        assert key in card, key
    assert card["weights_sha256"] == hashlib.sha256(swae.SHIPPED_WEIGHTS.read_bytes()).hexdigest()
    assert set(card["versions"]) >= {"torch", "numpy", "mujoco"}


# ---------------------------------------------------------------------------------------------- data + CLI
def test_dataset_uses_training_seeds_only_and_is_deterministic():
    train, val = split_seeds("train", 2), split_seeds("validation", 1)
    assert set(train).isdisjoint(val) and val.start == VALIDATION_SEED_START
    with pytest.raises(ValueError, match="TRAINING_SEEDS"):
        build_dataset(range(1_000_000, 1_000_001), 2)
    a = build_dataset(range(0, 1), 3)
    b = build_dataset(range(0, 1), 3)
    assert a.patches.shape == (9, 32, 32) and sorted(set(a.labels.tolist())) == [0, 1, 2]
    np.testing.assert_array_equal(a.patches, b.patches)
    assert np.abs(a.patches).max() < 1.5


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "offroad_sim.encoder", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=120)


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

    from offroad_sim.encoder_cli import build_parser

    card = json.loads((swae.SHIPPED_DIR / "model_card.json").read_text())
    args = build_parser().parse_args(["train"])
    assert args.seed == card["seed"] and args.lam == card["lambda"] and args.projections == card["K_projections"]
    assert args.roughness_weight == card["roughness_weight"] and args.balance_power == card["balance_power"]
    assert args.roughness_blocks == card["architecture"]["roughness_blocks"]
    assert args.roughness_range == card["architecture"]["roughness_range"]
    opt = card["optimiser"]
    assert (args.epochs, args.decoder_epochs, args.lr, args.decoder_lr, args.batch_size) == (
        opt["epochs"], opt["decoder_epochs"], opt["lr"], opt["decoder_lr"], opt["batch_size"])
    assert card["data"]["train_patches"] == 3 * args.train_seeds * args.poses
    assert args.l1_weight == card["l1_weight"] and not args.no_balance_kinds


def test_fingerprint_follows_the_codes_not_the_training_only_parts(random_weights):
    config, state, _ = swae.load_weights(random_weights)
    base = swae.SWAEEncoder(config, state).fingerprint
    refit = {k: (v + 1 if k.startswith(swae.TRAINING_ONLY_PREFIXES) else v) for k, v in state.items()}
    assert swae.SWAEEncoder(config, refit).fingerprint == base
    moved = dict(state, **{"res_fc.bias": state["res_fc.bias"] + 1e-3})
    assert swae.SWAEEncoder(config, moved).fingerprint != base


def test_cli_train_end_to_end_on_a_tiny_dataset(tmp_path):
    import json

    out = tmp_path / "w"
    result = _cli("train", "--out", str(out), "--data-cache", str(tmp_path / "cache"), "--train-seeds", "2",
                  "--val-seeds", "1", "--poses", "4", "--epochs", "1", "--decoder-epochs", "1", "--batch-size", "8",
                  "--no-progress")
    assert result.returncode == 0, result.stderr[-2000:]
    card = json.loads((out / "model_card.json").read_text())
    assert [h["phase"] for h in card["history"]] == ["joint", "decoder"]
    assert card["data"]["train_patches"] == 3 * 2 * 4 and card["data"]["heldout_patches"] == 3 * 1 * 4
    assert card["git_commit"] and set(card["versions"]) >= {"torch", "numpy", "mujoco"}
    assert card["weights_sha256"] == hashlib.sha256((out / "swae.npz").read_bytes()).hexdigest()
    assert set(card["heldout_reconstruction_mse_m2"]["swae"]) == {"concrete", "grass", "rock"}
    swae.SWAEEncoder.from_file(out / "swae.npz")  # the written weights load
