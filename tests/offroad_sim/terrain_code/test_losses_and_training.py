"""SWAE loss terms, the PCA initialisation, texture and roughness features, config, training phases."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from offroad_sim.footprint import FOOTPRINT
from offroad_sim.terrain_code.base import CODE_DIM
from offroad_sim.terrain_code.baselines import pca_fit, pca_reconstruct
from offroad_sim.terrain_code.losses import (
    random_directions,
    roughness_target,
    sample_prior,
    sliced_wasserstein,
    swae_loss,
)
from offroad_sim.terrain_code.network import GAIN_INIT, SWAEConfig, texture_features
from offroad_sim.terrain_code.torch_model import build_net, reconstruct
from offroad_sim.terrain_code.training import kind_balance_weights, train_swae


def test_sliced_wasserstein_is_near_zero_for_prior_samples_and_grows_with_shift():
    gen = torch.Generator().manual_seed(0)
    a, b = sample_prior(4096, CODE_DIM, gen), sample_prior(4096, CODE_DIM, gen)
    directions = random_directions(128, CODE_DIM, gen)
    same = float(sliced_wasserstein(a, b, directions))
    distances = [float(sliced_wasserstein(a + shift, b, directions)) for shift in (0.1, 0.3, 0.6)]
    assert same < 2e-3
    assert same < distances[0] < distances[1] < distances[2]
    # A shift s along every axis moves each unit projection by s * sum(theta): SW^2 = s^2 E[(sum theta)^2] = s^2.
    assert distances[2] == pytest.approx(0.36, rel=0.25)
    # Squeezing the codes toward 0 (collapsed latent) is also far from the prior.
    assert float(sliced_wasserstein(0.2 * a, b, directions)) > 20 * same


def test_sliced_wasserstein_rejects_mismatched_sets():
    with pytest.raises(ValueError, match="same shape"):
        sliced_wasserstein(torch.zeros(4, 16), torch.zeros(5, 16), torch.ones(3, 16))


def test_random_directions_are_unit_vectors():
    d = random_directions(50, CODE_DIM, torch.Generator().manual_seed(1))
    assert d.shape == (50, CODE_DIM)
    torch.testing.assert_close(d.norm(dim=1), torch.ones(50))


def test_loss_terms_are_reported_and_weighted(patches):
    net = build_net(seed=0)
    x = torch.from_numpy(patches) / net.config.input_scale
    rough = torch.from_numpy(roughness_target(patches))
    plain, terms = swae_loss(net, x, 0.0, 8, generator=torch.Generator().manual_seed(0))
    assert plain.item() == pytest.approx(terms["mse"], rel=1e-6)
    total, terms = swae_loss(net, x, 2.0, 8, 0.5, torch.Generator().manual_seed(0), rough, 0.1)
    expected = terms["mse"] + 0.5 * terms["l1"] + 2.0 * terms["sw"] + 0.1 * terms["roughness"]
    assert total.item() == pytest.approx(expected, rel=1e-5)


def test_sample_weights_weight_the_reconstruction_term(patches, randomised_net):
    net = randomised_net
    x = torch.from_numpy(patches) / net.config.input_scale
    weights = torch.linspace(0.5, 1.5, len(patches))
    total, terms = swae_loss(net, x, 0.0, 8, generator=torch.Generator().manual_seed(0), sample_weights=weights)
    per_patch = ((net(x)[1] - x) ** 2).flatten(1).mean(1).detach()
    assert terms["wmse"] == pytest.approx(float((weights * per_patch).mean()), rel=1e-5)
    assert terms["mse"] == pytest.approx(float(per_patch.mean()), rel=1e-5)
    assert total.item() == pytest.approx(terms["wmse"], rel=1e-6)


def test_kind_balance_weights_known_answer():
    labels = np.array([0, 0, 1, 2])
    baseline = {0: 1.0, 1: 2.0, 2: 4.0}
    fixed = kind_balance_weights(labels, baseline, {0: 1.0, 1: 1.0, 2: 1.0}, power=0.0)
    np.testing.assert_allclose(fixed, np.array([1, 1, 0.5, 0.25]) / 0.6875, rtol=1e-6)  # 1 / baseline, mean 1
    adaptive = kind_balance_weights(labels, baseline, {0: 2.0, 1: 1.0, 2: 1.0}, power=2.0)
    np.testing.assert_allclose(adaptive, np.array([4, 4, 0.5, 0.25]) / 2.1875, rtol=1e-6)  # kind 0 is behind
    assert adaptive.mean() == pytest.approx(1.0) and adaptive.dtype == np.float32


def test_initial_net_is_the_squashed_pca_projection_and_reconstruction(patches):
    """PCA initialisation: code = tanh(0.851 * whitened PCA coefficients), decode(encode(x)) = PCA-16."""
    net = build_net(seed=0, patches=patches)
    mean, comp = pca_fit(patches)
    coeff = (patches.reshape(len(patches), -1) - mean) @ comp.T
    codes, recon = reconstruct(net, patches)
    # Component signs are arbitrary per fit, so compare |code|.
    expected = np.tanh(GAIN_INIT * coeff / coeff.std(axis=0))
    np.testing.assert_allclose(np.abs(codes), np.abs(expected), atol=1e-4)
    np.testing.assert_allclose(recon, pca_reconstruct(patches, mean, comp), atol=2e-5)


def test_texture_features_torch_equals_numpy_and_orders_smooth_bumpy(patches):
    fwd, lat = np.meshgrid(FOOTPRINT.forward, FOOTPRINT.lateral, indexing="ij")
    smooth = (0.1 * fwd + 0.02 * lat**2)[None].astype(np.float32)
    bumpy = smooth + np.random.default_rng(0).normal(0, 0.01, smooth.shape).astype(np.float32)
    t_smooth, t_bumpy = texture_features(smooth), texture_features(bumpy)
    assert t_smooth.shape == (1, 4) and (t_bumpy > t_smooth + 0.5).all()
    net = build_net(seed=0)
    torch_tex = net.texture(torch.from_numpy(patches) / net.config.input_scale).numpy()
    np.testing.assert_allclose(torch_tex, texture_features(patches), atol=1e-5)


def test_roughness_target_orders_smooth_bumpy_rocky():
    fwd, lat = np.meshgrid(FOOTPRINT.forward, FOOTPRINT.lateral, indexing="ij")
    smooth = (0.1 * fwd + 0.02 * lat**2)[None]
    bumpy = smooth + np.random.default_rng(0).normal(0, 0.01, smooth.shape)
    r_smooth, r_bumpy = roughness_target(smooth), roughness_target(bumpy)
    assert r_smooth.shape == (1, 4)
    assert (r_bumpy > r_smooth + 1).all()
    # Clipped to a range: values inside it are unchanged, values outside saturate at its ends.
    both = np.concatenate([smooth, bumpy])
    raw, clipped = roughness_target(both, 1), roughness_target(both, 1, (-0.5, 0.5))
    np.testing.assert_array_equal(clipped, np.clip(raw, -0.5, 0.5))
    assert clipped.min() >= -0.5 and clipped.max() <= 0.5 and raw.min() < -0.5


def test_config_validates_the_roughness_range_and_round_trips_it():
    with pytest.raises(ValueError, match="low < high"):
        SWAEConfig(roughness_range=(1.0, 0.0))
    config = SWAEConfig(roughness_range=[0, 1])
    assert config.roughness_range == (0.0, 1.0)
    assert SWAEConfig(**config.to_dict()) == config


@pytest.mark.parametrize("balance_power", [0.0, 4.0])
def test_short_training_improves_on_its_pca_start(patches, balance_power):
    mean, comp = pca_fit(patches)
    pca_mse = float(((pca_reconstruct(patches, mean, comp) - patches) ** 2).mean())
    seen = []
    labels = np.arange(len(patches)) % 2
    net, history = train_swae(
        patches,
        epochs=6,
        batch_size=32,
        lr=1e-3,
        lam=0.0,
        n_projections=16,
        seed=0,
        labels=labels,
        balance_power=balance_power,
        callback=lambda e, t, n: seen.append(e) or {"extra": 1.0},
    )
    assert len(history) == 6 and seen == list(range(1, 7)) and history[0]["extra"] == 1.0
    assert "wmse" in history[0]
    _, recon = reconstruct(net, patches)
    assert float(((recon - patches) ** 2).mean()) < pca_mse
    assert not net.training


def test_decoder_phase_keeps_the_codes_and_lowers_the_reconstruction_error(patches):
    settings = dict(
        epochs=2, batch_size=32, lr=1e-3, lam=0.01, n_projections=16, seed=0, labels=np.arange(len(patches)) % 2
    )
    joint, joint_history = train_swae(patches, **settings)
    refit, history = train_swae(patches, decoder_epochs=4, **settings)
    assert [h["phase"] for h in history] == ["joint"] * 2 + ["decoder"] * 4
    assert [h["epoch"] for h in history] == list(range(1, 7))
    assert history[:2] == joint_history  # the joint phase is the same run
    x = torch.from_numpy(patches) / joint.config.input_scale
    with torch.no_grad():
        assert torch.equal(joint.encode(x), refit.encode(x))  # what the env sees is unchanged
    for name, value in joint.state_dict().items():
        if not name.startswith("decoder_mlp."):
            assert torch.equal(value, refit.state_dict()[name]), name
    errors = [float(((reconstruct(net, patches)[1] - patches) ** 2).mean()) for net in (joint, refit)]
    assert errors[1] < errors[0]
