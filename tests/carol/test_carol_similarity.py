"""Similarity: prediction errors (eq. 3: sum/mean, raw/normalized), weights (eq. 4), the sanity check."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from carol import (
    DEFAULT_TEMPERATURE,
    Transitions,
    collect_transitions,
    context_weights,
    fit_transition_model,
    prediction_errors,
    weight_interval,
)
from carol import similarity_weights as sw


@pytest.mark.parametrize(
    "errors", [[0.0, 1e6], [1e6, 1e6 + 1.0], [1e6, 1e6, 1e6], [3.0, 1.0, 2.0, 0.5], [0.0], [-5.0, 5.0]]
)
@pytest.mark.parametrize("temperature", [1.0, 1e-3, 100.0])
def test_weights_are_finite_normalised_and_ordered(errors, temperature):
    w = sw(errors, temperature)
    assert np.all(np.isfinite(w)) and np.all(w >= 0)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    order = np.argsort(errors, kind="stable")
    assert np.all(np.diff(w[order]) <= 1e-15)  # smaller error, larger weight


def test_weights_ties_uniform_and_known_values():
    np.testing.assert_allclose(sw([1e6, 1e6, 1e6, 1e6]), 0.25)
    np.testing.assert_allclose(sw([0.0, np.log(3.0)], temperature=1.0), [0.75, 0.25])  # eq. 4 as written
    np.testing.assert_allclose(sw([0.0, 1.0], temperature=0.5), [1 / (1 + np.exp(-2)), np.exp(-2) / (1 + np.exp(-2))])
    assert sw([0.0, 1e6])[0] == 1.0


def test_weights_permutation_equivariant():
    rng = np.random.default_rng(0)
    errors = rng.exponential(size=6) * 10
    perm = rng.permutation(6)
    np.testing.assert_allclose(sw(errors[perm], 0.7), sw(errors, 0.7)[perm])


@pytest.mark.parametrize("bad", [[], [np.nan, 1.0], [np.inf], [[1.0, 2.0]]])
def test_weights_reject_bad_errors(bad):
    with pytest.raises(ValueError):
        sw(bad)


def test_weights_reject_bad_temperature():
    for t in (0.0, -1.0, np.inf):
        with pytest.raises(ValueError, match="temperature"):
            sw([1.0, 2.0], t)


@pytest.fixture(scope="module")
def gravity_models():
    """Transition models fitted on Pendulum with g=5 and g=15 (differently parameterised versions)."""
    models = []
    for i, g in enumerate((5.0, 15.0)):
        d = collect_transitions(gym.make("Pendulum-v1", g=g), 2000, seed=i)
        models.append(fit_transition_model(d.obs, d.actions, d.next_obs, epochs=40, seed=0)[0])
    return models


@pytest.mark.parametrize("k,g", [(0, 5.0), (1, 15.0)])
@pytest.mark.parametrize(
    "options",
    [
        {"reduction": "mean", "space": "normalized", "temperature": 0.1},  # context_weights' defaults
        {"reduction": "sum", "space": "raw", "temperature": 1.0},  # eqs. 3-4 as written
    ],
)
def test_sanity_check_data_from_version_k_gives_wk_above_09(gravity_models, k, g, options):
    data = collect_transitions(gym.make("Pendulum-v1", g=g), 400, seed=100 + k)
    w = context_weights(gravity_models, data, **options)
    assert w[k] > 0.9


def test_context_weights_defaults(gravity_models):
    """One default temperature: context_weights is similarity_weights of the errors, both at their defaults."""
    data = collect_transitions(gym.make("Pendulum-v1", g=5.0), 400, seed=7)
    errors = prediction_errors(gravity_models, data)
    np.testing.assert_allclose(context_weights(gravity_models, data), sw(errors))
    np.testing.assert_allclose(sw(errors), sw(errors, temperature=DEFAULT_TEMPERATURE))


def test_sum_scales_with_samples_mean_does_not(gravity_models):
    d = collect_transitions(gym.make("Pendulum-v1", g=10.0), 300, seed=3)
    doubled = Transitions(*(np.concatenate([x, x]) for x in (d.obs, d.actions, d.next_obs)))
    mean1 = prediction_errors(gravity_models, d, reduction="mean")
    np.testing.assert_allclose(prediction_errors(gravity_models, doubled, reduction="mean"), mean1, rtol=1e-6)
    np.testing.assert_allclose(prediction_errors(gravity_models, d, reduction="sum"), 300 * mean1, rtol=1e-6)
    np.testing.assert_allclose(prediction_errors(gravity_models, doubled, reduction="sum"), 600 * mean1, rtol=1e-6)


def test_raw_vs_normalized_space(gravity_models):
    d = collect_transitions(gym.make("Pendulum-v1", g=10.0), 300, seed=4)
    raw = prediction_errors(gravity_models, (d.obs, d.actions, d.next_obs), space="raw")
    manual = [((m.predict(d.obs, d.actions) - d.next_obs) ** 2).sum(1).mean() for m in gravity_models]
    np.testing.assert_allclose(raw, manual, rtol=1e-5)
    var = (d.next_obs - d.obs).var(0)
    normalized = prediction_errors(gravity_models, d, space="normalized")
    manual_n = [(((m.predict(d.obs, d.actions) - d.next_obs) ** 2) / var).sum(1).mean() for m in gravity_models]
    np.testing.assert_allclose(normalized, manual_n, rtol=1e-4)


def test_normalized_errors_do_not_depend_on_units():
    """Rescaling one state dimension (a change of units) leaves normalized errors unchanged, not raw ones."""
    scale = np.array([1.0, 1.0, 100.0], dtype=np.float32)
    errs = {"raw": [], "normalized": []}
    for s in (np.ones(3, dtype=np.float32), scale):
        models = []
        for i, g in enumerate((5.0, 15.0)):
            d = collect_transitions(gym.make("Pendulum-v1", g=g), 800, seed=i)
            models.append(fit_transition_model(d.obs * s, d.actions, d.next_obs * s, epochs=10, seed=0)[0])
        t = collect_transitions(gym.make("Pendulum-v1", g=10.0), 300, seed=9)
        for space in errs:
            errs[space].append(prediction_errors(models, (t.obs * s, t.actions, t.next_obs * s), space=space))
    np.testing.assert_allclose(errs["normalized"][0], errs["normalized"][1], rtol=2e-3)
    assert not np.allclose(errs["raw"][0], errs["raw"][1], rtol=0.5)


def test_prediction_errors_input_checks(gravity_models):
    d = collect_transitions(gym.make("Pendulum-v1"), 10, seed=0)
    other, _ = fit_transition_model(d.obs, d.actions, d.next_obs, target_dims=[2], epochs=1)
    with pytest.raises(ValueError, match="target_dims"):
        prediction_errors([gravity_models[0], other], d)
    with pytest.raises(ValueError, match="reduction"):
        prediction_errors(gravity_models, d, reduction="trimmed")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="space"):
        prediction_errors(gravity_models, d, space="whitened")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one model"):
        prediction_errors([], d)


def test_robust_reductions_known_answers_and_outliers(gravity_models):
    """huber equals mean while every per-dim RMS error is within HUBER_DELTA, and grows only linearly with one
    huge outlier (mean grows with its square); median ignores it."""
    from carol.similarity import HUBER_DELTA, _reduce

    small = torch.tensor([0.1, 0.2, 0.3], dtype=torch.float64)  # per-sample squared errors over 3 dims
    assert float(_reduce(small, "huber", 3)) == pytest.approx(float(small.mean()))
    assert float(_reduce(small, "median", 3)) == pytest.approx(0.2)
    outlier = torch.cat([small, torch.tensor([3.0e4], dtype=torch.float64)])
    rms = (3.0e4 / 3) ** 0.5
    expected = (0.1 + 0.2 + 0.3 + 3 * (2 * HUBER_DELTA * rms - HUBER_DELTA**2)) / 4
    assert float(_reduce(outlier, "huber", 3)) == pytest.approx(expected)
    assert float(_reduce(outlier, "mean", 3)) > 20 * float(_reduce(outlier, "huber", 3))
    assert float(_reduce(outlier, "median", 3)) == pytest.approx(0.25)
    d = collect_transitions(gym.make("Pendulum-v1", g=5.0), 300, seed=11)
    for reduction in ("huber", "median"):
        w = context_weights(gravity_models, d, reduction=reduction)
        assert w[0] > 0.9, (reduction, w)


def _episodes(g: float, n: int, steps: int, seed: int) -> tuple[Transitions, list[int]]:
    """`n` Pendulum episodes of `steps` random steps each at gravity `g`, concatenated, and their lengths."""
    parts = [collect_transitions(gym.make("Pendulum-v1", g=g), steps, seed=seed + i) for i in range(n)]
    data = Transitions.concatenate(parts)
    return data, [steps] * n


def test_weight_interval_brackets_the_weights_and_narrows_with_data(gravity_models):
    """The interval holds the point weight; a target between the sources (g = 10) leaves the weights open, and
    four times the episodes narrow them; a source's own data pin its weight near 1."""
    few, few_lengths = _episodes(10.0, 5, 40, seed=200)
    many, many_lengths = _episodes(10.0, 20, 40, seed=200)
    w = context_weights(gravity_models, few, temperature=0.05)
    interval = weight_interval(gravity_models, few, few_lengths, temperature=0.05, seed=1)
    assert interval.shape == (2, 2)
    assert np.all(interval[:, 0] <= w + 1e-12) and np.all(w <= interval[:, 1] + 1e-12)
    narrow = weight_interval(gravity_models, many, many_lengths, temperature=0.05, seed=1)
    assert np.ptp(narrow, axis=1).max() < np.ptp(interval, axis=1).max()
    own, own_lengths = _episodes(5.0, 10, 40, seed=300)
    assert weight_interval(gravity_models, own, own_lengths)[0, 0] > 0.9
    own_boundaries = weight_interval(gravity_models, own)  # the transitions' own episode_lengths
    np.testing.assert_array_equal(own_boundaries, weight_interval(gravity_models, own, own_lengths))


def test_weight_interval_is_deterministic_and_equals_the_point_estimate_for_identical_episodes(gravity_models):
    data, lengths = _episodes(10.0, 6, 30, seed=400)
    first = weight_interval(gravity_models, data, lengths, seed=3)
    np.testing.assert_array_equal(first, weight_interval(gravity_models, data, lengths, seed=3))
    one, _ = _episodes(10.0, 1, 30, seed=400)
    copies = Transitions.concatenate([one] * 4)
    same = weight_interval(gravity_models, copies, [30] * 4)
    np.testing.assert_allclose(same, np.repeat(context_weights(gravity_models, one)[:, None], 2, axis=1), atol=1e-9)


def test_weight_interval_input_checks(gravity_models):
    data, lengths = _episodes(10.0, 3, 10, seed=0)
    for bad in ([10, 10], [10, 10, 11], [30, 0, 0], []):
        with pytest.raises(ValueError, match="episode_lengths"):
            weight_interval(gravity_models, data, bad)
    with pytest.raises(ValueError, match="episode boundaries"):
        weight_interval(gravity_models, (data.obs, data.actions, data.next_obs))
    with pytest.raises(ValueError, match="level"):
        weight_interval(gravity_models, data, lengths, level=1.0)
    with pytest.raises(ValueError, match="resamples"):
        weight_interval(gravity_models, data, lengths, resamples=0)
    with pytest.raises(ValueError, match="reduction"):
        weight_interval(gravity_models, data, lengths, reduction="trimmed")  # type: ignore[arg-type]


def test_weight_interval_predicts_how_far_the_weights_move_between_datasets(gravity_models):
    """What the bootstrap claims, checked against its definition: from one dataset it estimates the spread of
    the weight over other datasets of the same size on the same target. Over 20 independent 8-episode datasets
    at g = 10 (between the sources, where the weight is uncertain) the seeds' 90% range and the median
    single-dataset bootstrap width agree within a factor of 2 (here about 0.63 and 0.56)."""
    weights, widths = [], []
    for k in range(20):
        data, lengths = _episodes(10.0, 8, 25, seed=1000 + 100 * k)
        weights.append(context_weights(gravity_models, data, temperature=0.05)[0])
        widths.append(np.ptp(weight_interval(gravity_models, data, lengths, temperature=0.05, seed=k)[0]))
    low, high = np.quantile(weights, [0.05, 0.95])
    assert 0.5 < np.median(widths) / (high - low) < 2.0
