"""Transition model: fitting, held-out report, determinism, dims/delta options, save/load and load errors."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from carol import (
    PAPER_TRANSITION_HIDDEN,
    TransitionModel,
    TransitionModelLoadError,
    collect_transitions,
    fit_transition_model,
    load_transition_model,
)


@pytest.fixture(scope="module")
def pendulum_data():
    return collect_transitions(gym.make("Pendulum-v1"), 1500, seed=0)


def test_fit_beats_no_change_baseline_and_reports_heldout_error(pendulum_data):
    d = pendulum_data
    model, report = fit_transition_model(d.obs, d.actions, d.next_obs, epochs=40, seed=0, val_fraction=0.2)
    assert model.hidden == PAPER_TRANSITION_HIDDEN
    assert (report.n_train, report.n_val) == (1200, 300)
    assert report.val_mse is not None and report.val_nochange_mse is not None
    assert report.val_mse < 0.05 * report.val_nochange_mse
    assert len(report.val_mse_per_dim) == 3 and len(report.loss_history) == 40
    assert report.loss_history[-1] < report.loss_history[0]


def test_normalised_heldout_error_is_free_of_units(pendulum_data):
    """val_error_normalized is on eq. 3's normalised scale: a change of units of one dim (x 100) multiplies the
    raw val_mse's share of that dim but leaves the normalised figure as it was."""
    d = pendulum_data
    scale = np.array([1.0, 1.0, 100.0], np.float32)
    _, report = fit_transition_model(d.obs, d.actions, d.next_obs, epochs=20, seed=0)
    _, scaled = fit_transition_model(d.obs * scale, d.actions, d.next_obs * scale, epochs=20, seed=0)
    assert scaled.val_error_normalized == pytest.approx(report.val_error_normalized, rel=1e-3)
    assert scaled.val_mse > 10 * report.val_mse
    assert 0 < report.val_error_normalized < 3  # better than predicting the average change on each of 3 dims


def test_fit_is_deterministic_per_seed(pendulum_data):
    d = pendulum_data
    kwargs = {"epochs": 3, "val_fraction": 0.2}
    a, _ = fit_transition_model(d.obs, d.actions, d.next_obs, seed=1, **kwargs)
    b, _ = fit_transition_model(d.obs, d.actions, d.next_obs, seed=1, **kwargs)
    c, _ = fit_transition_model(d.obs, d.actions, d.next_obs, seed=2, **kwargs)
    for key, value in a.state_dict().items():
        assert torch.equal(value, b.state_dict()[key])
    assert not torch.equal(a.net[0].weight, c.net[0].weight)


def test_dims_selection_delta_option_and_no_validation(pendulum_data):
    d = pendulum_data
    model, report = fit_transition_model(
        d.obs,
        d.actions,
        d.next_obs,
        hidden=(8,),
        epochs=2,
        input_dims=[2],
        target_dims=[2],
        predict_delta=False,
        val_fraction=0.0,
    )
    assert model.predict(d.obs[:5], d.actions[:5]).shape == (5, 1)
    assert model.net[0].in_features == 2  # one state dim + one action dim
    assert report.val_mse is None and report.n_val == 0
    with pytest.raises(ValueError, match="target_dims"):
        fit_transition_model(d.obs, d.actions, d.next_obs, target_dims=[3], epochs=1)
    with pytest.raises(ValueError, match="val_fraction"):
        fit_transition_model(d.obs, d.actions, d.next_obs, val_fraction=1.0)


def test_discrete_actions_are_one_hot():
    d = collect_transitions(gym.make("CartPole-v1"), 600, seed=0)
    model, report = fit_transition_model(
        d.obs, d.actions, d.next_obs, epochs=60, batch_size=32, n_discrete_actions=2, seed=0
    )
    assert model.net[0].in_features == 4 + 2
    assert report.val_mse < 0.01 * report.val_nochange_mse
    flipped = model.predict(d.obs[:50], 1 - d.actions[:50])
    assert not np.allclose(flipped, model.predict(d.obs[:50], d.actions[:50]), atol=1e-3)


def test_save_load_round_trip_is_small_and_exact(tmp_path: Path, pendulum_data):
    d = pendulum_data
    model, _ = fit_transition_model(d.obs, d.actions, d.next_obs, epochs=2, target_dims=[0, 2], seed=0)
    path = model.save(tmp_path / "sub" / "f.pt")
    assert path.stat().st_size < 50_000
    loaded = load_transition_model(path)
    assert loaded.metadata == model.metadata
    json.dumps(loaded.metadata)
    np.testing.assert_array_equal(loaded.predict(d.obs, d.actions), model.predict(d.obs, d.actions))
    assert not list(path.parent.glob("*.tmp"))


def test_load_errors_name_the_file(tmp_path: Path):
    missing = tmp_path / "nope.pt"
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        TransitionModel.load(missing)
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a torch file")
    with pytest.raises(TransitionModelLoadError, match="corrupt.pt"):
        TransitionModel.load(corrupt)
    wrong = tmp_path / "wrong.pt"
    torch.save({"a": torch.zeros(1)}, wrong)
    with pytest.raises(TransitionModelLoadError, match="wrong.pt"):
        TransitionModel.load(wrong)


def test_collect_transitions_keep_filters_steps_but_not_the_stream():
    every = collect_transitions(gym.make("Pendulum-v1"), 200, seed=3)
    upright = collect_transitions(gym.make("Pendulum-v1"), 200, seed=3, keep=lambda s, s2, done: s[2] > 0)
    mask = every.obs[:, 2] > 0  # positive angular velocity
    assert 0 < len(upright) < len(every)
    np.testing.assert_array_equal(upright.obs, every.obs[mask])  # same env steps, only the kept rows
    np.testing.assert_array_equal(upright.next_obs, every.next_obs[mask])
    with pytest.raises(ValueError, match="no transition"):
        collect_transitions(gym.make("Pendulum-v1"), 10, seed=3, keep=lambda s, s2, done: False)


def test_transitions_concatenate_keeps_order_and_refuses_nothing():
    from carol import Transitions

    first = Transitions(np.zeros((2, 3)), np.zeros((2, 1)), np.ones((2, 3)))
    second = Transitions(np.full((1, 3), 2.0), np.ones((1, 1)), np.full((1, 3), 3.0))
    both = Transitions.concatenate([first, second])
    assert len(both) == 3
    np.testing.assert_array_equal(both.obs[:, 0], [0.0, 0.0, 2.0])
    np.testing.assert_array_equal(both.actions[:, 0], [0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="at least one part"):
        Transitions.concatenate([])
