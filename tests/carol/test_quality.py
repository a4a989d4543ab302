"""carol.quality: quality-aware weights, advantages from quality trials, eta chosen on training targets."""

import numpy as np
import pytest

from carol.quality import QualityEvidence, choose_eta, quality_weights, source_advantages
from carol.similarity import similarity_weights


@pytest.mark.parametrize("temperature", [1e-3, 0.1, 7.0])
def test_eta_zero_is_plain_carol_exactly(temperature):
    rng = np.random.default_rng(0)
    for _ in range(20):
        errors, advantages = rng.exponential(size=3), rng.uniform(size=3)
        np.testing.assert_array_equal(
            quality_weights(errors, advantages, temperature, 0.0), similarity_weights(errors, temperature)
        )


def test_weights_are_the_tilted_softmax():
    errors, advantages, t, eta = np.array([0.2, 0.5]), np.array([0.46, 0.64]), 0.1, 3.0
    logits = -errors / t + eta * advantages
    expected = np.exp(logits - logits.max()) / np.exp(logits - logits.max()).sum()
    np.testing.assert_allclose(quality_weights(errors, advantages, t, eta), expected, rtol=1e-12)


def test_a_larger_eta_moves_weight_to_the_better_source():
    errors, advantages = np.array([0.10, 0.16]), np.array([0.46, 0.64])  # dynamics say 0, quality says 1
    w = [quality_weights(errors, advantages, 0.1, eta)[1] for eta in (0.0, 1.0, 4.0, 16.0)]
    assert w[0] < 0.5 < w[-1]
    assert all(a < b for a, b in zip(w[:-1], w[1:], strict=True))


def test_equal_advantages_change_nothing_and_shifts_do_not_matter():
    errors = np.array([0.3, 0.1, 0.2])
    np.testing.assert_allclose(quality_weights(errors, [0.5] * 3, 0.1, 5.0), similarity_weights(errors, 0.1))
    a = np.array([0.1, 0.9, 0.4])
    np.testing.assert_allclose(quality_weights(errors, a, 0.1, 2.0), quality_weights(errors, a + 10.0, 0.1, 2.0))


def test_large_values_stay_finite_or_are_refused():
    w = quality_weights([1e-300, 1e300], [0.0, 1e3], 0.1, 1e3)
    assert np.all(np.isfinite(w)) and np.isclose(w.sum(), 1.0)
    with pytest.raises(ValueError, match="overflows"):
        quality_weights([0.1, 0.2], [0.0, 1e300], 0.1, 1e300)


@pytest.mark.parametrize(
    "advantages, eta", [([0.1], 1.0), ([0.1, np.nan], 1.0), ([0.1, 0.2], -1.0), ([0.1, 0.2], np.inf)]
)
def test_bad_input_is_refused(advantages, eta):
    with pytest.raises(ValueError):
        quality_weights([0.1, 0.2], advantages, 0.1, eta)


def test_source_advantages_are_mean_scores():
    np.testing.assert_allclose(source_advantages([[1, 0, 1, 1], [0, 0, 1, 0]]), [0.75, 0.25])
    for bad in ([], [[1, 0], []], [[1, np.nan]]):
        with pytest.raises(ValueError):
            source_advantages(bad)


def _crossover(errors, advantages, success):
    return QualityEvidence(np.array(errors), np.array(advantages), np.array(success))


def test_choose_eta_follows_success_where_dynamics_mislead():
    targets = {
        "t1": _crossover([0.10, 0.16], [0.40, 0.70], [0.45, 0.65]),
        "t2": _crossover([0.20, 0.10], [0.80, 0.50], [0.75, 0.50]),
    }
    choice = choose_eta(targets, 0.1)
    assert choice.eta > 0
    assert choice.scores[choice.eta] > choice.scores[0.0]


def test_choose_eta_keeps_plain_carol_when_the_sources_succeed_alike():
    targets = {"own": _crossover([0.05, 0.50], [1.0, 0.4], [0.6, 0.6])}
    choice = choose_eta(targets, 0.1, etas=[4.0, 0.0, 1.0])
    assert choice.eta == 0.0 and set(choice.scores) == {0.0, 1.0, 4.0}
    with pytest.raises(ValueError):
        choose_eta({}, 0.1)
