"""carol.online: streaming weights (consistency with the batch weights, switch latency, symmetry, numerical
range, bad streams), the mixture policy and the Gymnasium wrapper."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

import carol
from carol.online import INFO_KEY, MAX_ERROR, MixturePolicy, OnlineWeights, OnlineWeightsWrapper, change_variance

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = [ROOT / "policies" / name / "transition.pt" for name in ("concrete", "grass")]


def linear_model(gain: float) -> carol.TransitionModel:
    """A 1-D source whose dynamics are s' = s + gain * a (one linear layer, identity normalisation)."""
    model = carol.TransitionModel(1, 1, hidden=())
    with torch.no_grad():
        linear(model).weight.copy_(torch.tensor([[0.0, gain]]))
        linear(model).bias.zero_()
    return model.eval()


def linear(model: carol.TransitionModel) -> torch.nn.Linear:
    """The first layer of `model`'s network."""
    layer = model.net[0]
    assert isinstance(layer, torch.nn.Linear)
    return layer


def line_stream(gains: list[float], seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Transitions of s' = s + g_t a_t with actions of magnitude 1 and random sign (one per gain)."""
    rng = np.random.default_rng(seed)
    actions = rng.choice([-1.0, 1.0], size=(len(gains), 1))
    steps = np.asarray(gains)[:, None] * actions
    obs = np.concatenate([[[0.0]], np.cumsum(steps, axis=0)[:-1]])
    return obs, actions, obs + steps


def random_transitions(n: int, obs_dim: int, act_dim: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, obs_dim)).astype(np.float32)
    actions = rng.uniform(-1, 1, size=(n, act_dim)).astype(np.float32)
    return obs, actions, (obs + 0.1 * rng.normal(size=obs.shape)).astype(np.float32)


def shipped_models() -> list[carol.TransitionModel]:
    return [carol.load_transition_model(p) for p in SHIPPED]


def first_crossing(weights: np.ndarray, start: int) -> int:
    """Steps after `start` until source 1's weight first exceeds source 0's (weights: one row per step)."""
    later = np.nonzero(weights[start:, 1] > weights[start:, 0])[0]
    assert len(later), "the weights never crossed"
    return int(later[0]) + 1


@pytest.mark.parametrize("space", ["raw", "normalized"])
def test_without_forgetting_the_weights_are_carols_batch_weights(space: str) -> None:
    models = shipped_models()
    data = random_transitions(64, 23, 2)
    scale = change_variance(data, models[0].target_dims) if space == "normalized" else None
    batch = OnlineWeights(models, 0.1, scale=scale)
    weights = batch.update(*data)
    one_by_one = OnlineWeights(models, 0.1, scale=scale)
    for row in zip(*data, strict=True):
        stepped = one_by_one.update(*row)
    # Eq. 3's errors agree to the float32 precision of carol's torch path; eq. 4 on them is the same function.
    errors = carol.prediction_errors(models, data, space=space)  # type: ignore[arg-type]
    np.testing.assert_allclose(batch.mean_errors, errors, rtol=1e-5)
    np.testing.assert_allclose(weights, carol.similarity_weights(batch.mean_errors, 0.1), rtol=1e-12)
    np.testing.assert_allclose(stepped, weights, rtol=1e-9, atol=1e-300)
    assert batch.effective_count == one_by_one.effective_count == 64


def test_one_batch_equals_the_same_transitions_one_at_a_time_with_forgetting() -> None:
    models = shipped_models()
    data = random_transitions(50, 23, 2, seed=3)
    batch, stepped = OnlineWeights(models, 0.5, half_life=7.0), OnlineWeights(models, 0.5, half_life=7.0)
    batch.update(*(x[:10] for x in data))
    batch.update(*(x[10:] for x in data))
    for row in zip(*data, strict=True):
        stepped.update(*row)
    np.testing.assert_allclose(batch.weights, stepped.weights, rtol=1e-12)
    np.testing.assert_allclose(batch.mean_errors, stepped.mean_errors, rtol=1e-12)
    assert batch.effective_count == pytest.approx(stepped.effective_count, rel=1e-12)


def test_models_of_different_depths_widths_and_inputs_predict_as_in_torch() -> None:
    torch.manual_seed(0)
    models = [
        carol.TransitionModel(5, 2, hidden=(), target_dims=[1, 3]),
        carol.TransitionModel(5, 2, hidden=(8,), input_dims=[0, 1], target_dims=[1, 3], predict_delta=False),
        carol.TransitionModel(5, 2, hidden=(16, 32, 16), input_dims=[4, 2, 3], target_dims=[1, 3]),
    ]
    for m in models:
        m.in_mean.normal_()
        m.in_std.uniform_(0.5, 2.0)
        m.out_mean.normal_()
        m.out_std.uniform_(0.5, 2.0)
    data = random_transitions(40, 5, 2, seed=1)
    online = OnlineWeights(models, 1.0)
    online.update(*data)
    np.testing.assert_allclose(online.mean_errors, carol.prediction_errors(models, data, space="raw"), rtol=1e-5)


def test_discrete_actions_are_one_hot_as_in_torch() -> None:
    torch.manual_seed(0)
    models = [carol.TransitionModel(4, 1, hidden=(8,), n_discrete_actions=3) for _ in range(2)]
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(30, 4)).astype(np.float32)
    data = (obs, rng.integers(0, 3, size=30), obs + 0.1)
    online = OnlineWeights(models, 1.0)
    online.update(*data)
    np.testing.assert_allclose(online.mean_errors, carol.prediction_errors(models, data, space="raw"), rtol=1e-5)
    with pytest.raises(ValueError, match="integers in"):
        online.update(obs[0], 3, obs[0])


@pytest.mark.parametrize("half_life", [5.0, 20.0])
@pytest.mark.parametrize(("gain_after", "gap_after"), [(2.0, 1.0), (3.0, 3.0)])
def test_after_a_switch_the_weights_cross_within_the_documented_steps(
    half_life: float, gain_after: float, gap_after: float
) -> None:
    # Sources s' = s + a and s' = s + 2a; the data follow the first for k steps, then gain_after. With |a| = 1
    # the errors are constant: (0, 1) before (gap 1), ((gain_after - 1)^2, (gain_after - 2)^2) after.
    k = 200
    online = OnlineWeights([linear_model(1.0), linear_model(2.0)], 0.1, half_life=half_life)
    trace = np.stack([online.update(*row) for row in zip(*line_stream([1.0] * k + [gain_after] * 60), strict=True)])
    assert trace[k - 1, 0] > 0.99
    bound = math.ceil(half_life * math.log2(1 + 1.0 / gap_after))
    assert bound - 1 <= first_crossing(trace, k) <= bound


def test_without_forgetting_the_crossing_waits_as_long_as_the_first_regime() -> None:
    k = 50
    online = OnlineWeights([linear_model(1.0), linear_model(2.0)], 0.1)
    trace = np.stack([online.update(*row) for row in zip(*line_stream([1.0] * k + [2.0] * 80), strict=True)])
    # Equal evidence (a tie) after k post-switch steps: the first regime still wins one step before.
    assert trace[2 * k - 2, 0] > trace[2 * k - 2, 1]
    np.testing.assert_allclose(trace[2 * k - 1], [0.5, 0.5], rtol=1e-9)
    assert trace[2 * k, 1] > trace[2 * k, 0]


def test_weights_are_permutation_equivariant() -> None:
    torch.manual_seed(2)
    models = [carol.TransitionModel(4, 2, hidden=(8, 8)) for _ in range(3)]
    data = random_transitions(40, 4, 2, seed=5)
    order = [2, 0, 1]
    plain = OnlineWeights(models, 0.3, half_life=10.0)
    permuted = OnlineWeights([models[i] for i in order], 0.3, half_life=10.0)
    for row in zip(*data, strict=True):
        np.testing.assert_allclose(permuted.update(*row), plain.update(*row)[order], rtol=1e-9)
    errors = np.random.default_rng(0).exponential(size=(20, 3))
    np.testing.assert_array_equal(permuted.observe_errors(errors[:, order]), plain.observe_errors(errors)[order])


@pytest.mark.parametrize("temperature", [1e-3, 0.1, 1e3])
def test_weights_stay_finite_for_errors_of_any_size(temperature: float) -> None:
    rng = np.random.default_rng(0)
    online = OnlineWeights([linear_model(g) for g in (1.0, 2.0, 3.0)], temperature, half_life=3.0)
    for _ in range(200):
        weights = online.observe_errors(10.0 ** rng.uniform(-300, 300, size=(int(rng.integers(1, 4)), 3)))
        assert np.all(np.isfinite(weights)) and np.all(weights >= 0) and weights.sum() == pytest.approx(1.0)
    fresh = OnlineWeights([linear_model(1.0), linear_model(2.0)], temperature)
    np.testing.assert_array_equal(fresh.observe_errors([1e-300, 1e300]), [1.0, 0.0])
    fresh.reset()
    np.testing.assert_array_equal(fresh.observe_errors([np.inf, 1e300]), [0.5, 0.5])  # inf counts as MAX_ERROR
    assert MAX_ERROR == 1e300


@pytest.mark.parametrize("size", [1e150, 1e200])
def test_huge_transitions_give_finite_weights(size: float) -> None:
    online = OnlineWeights([linear_model(1.0), linear_model(2.0)], 0.1)
    weights = online.update([size], [1.0], [size + 1.5 * size])  # squared errors overflow at 1e200
    assert np.all(np.isfinite(weights)) and weights.sum() == pytest.approx(1.0)
    assert not online.excluded.any()


@pytest.mark.parametrize("where", [0, 1, 2])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_transition_is_refused_and_changes_nothing(where: int, bad: float) -> None:
    online = OnlineWeights([linear_model(1.0), linear_model(2.0)], 0.1, half_life=4.0)
    online.update(*line_stream([1.0] * 5))
    before = (online.weights, online.mean_errors, online.effective_count)
    row = [np.array([[0.0], [1.0]]), np.array([[1.0], [1.0]]), np.array([[1.0], [2.0]])]
    row[where][1, 0] = bad
    with pytest.raises(ValueError, match="NaN or inf"):
        online.update(*row)
    np.testing.assert_array_equal(online.weights, before[0])
    np.testing.assert_array_equal(online.mean_errors, before[1])
    assert online.effective_count == before[2]


def test_bad_shapes_and_errors_are_refused() -> None:
    online = OnlineWeights([linear_model(1.0), linear_model(2.0)], 0.1)
    with pytest.raises(ValueError, match="a transition needs 1 obs"):
        online.update([0.0], [1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="a transition needs 1 obs"):
        online.update([[0.0], [1.0]], [[1.0], [1.0]], [1.0])
    with pytest.raises(ValueError, match="n_sources=2"):
        online.observe_errors([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="non-negative"):
        online.observe_errors([1.0, -2.0])
    assert online.effective_count == 0


def broken_model() -> carol.TransitionModel:
    """A 1-D source whose predictions are NaN."""
    model = linear_model(1.0)
    with torch.no_grad():
        linear(model).bias.fill_(float("nan"))
    return model


def test_a_model_with_non_finite_predictions_is_excluded_without_poisoning_the_rest() -> None:
    data = line_stream([2.0] * 10 + [1.0] * 10)
    online = OnlineWeights([linear_model(1.0), broken_model(), linear_model(2.0)], 0.5, half_life=5.0)
    healthy = OnlineWeights([linear_model(1.0), linear_model(2.0)], 0.5, half_life=5.0)
    for row in zip(*data, strict=True):
        weights, expected = online.update(*row), healthy.update(*row)
        assert weights[1] == 0.0
        np.testing.assert_allclose(weights[[0, 2]], expected, rtol=1e-12)
    np.testing.assert_array_equal(online.excluded, [False, True, False])
    online.reset()
    assert not online.excluded.any()
    np.testing.assert_array_equal(online.weights, np.full(3, 1 / 3))


def test_when_every_model_would_be_excluded_update_raises_and_changes_nothing() -> None:
    online = OnlineWeights([broken_model(), linear_model(1.0)], 0.1)
    online.update([0.0], [1.0], [1.0])
    before = online.weights
    with pytest.raises(ValueError, match="no weights remain"):
        online.observe_errors([0.0, np.nan])
    np.testing.assert_array_equal(online.weights, before)
    np.testing.assert_array_equal(online.excluded, [True, False])


def test_forgetting_bounds_the_evidence() -> None:
    online = OnlineWeights([linear_model(1.0), linear_model(2.0)], 0.1, half_life=10.0)
    for _ in range(2000):
        online.observe_errors([0.1, 0.2])
    limit = 1 / (1 - 0.5 ** (1 / 10))
    assert online.effective_count <= limit * (1 + 1e-12)
    assert online.effective_count == pytest.approx(limit, rel=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"temperature": 0.0}, "temperature"),
        ({"temperature": math.nan}, "temperature"),
        ({"half_life": 0.0}, "half_life"),
        ({"half_life": math.inf}, "half_life"),
        ({"scale": [1.0, 1.0]}, "scale"),
        ({"scale": [-1.0]}, "scale"),
    ],
)
def test_bad_settings_are_refused(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        OnlineWeights([linear_model(1.0)], **kwargs)


def test_models_that_cannot_be_compared_are_refused() -> None:
    with pytest.raises(ValueError, match="at least one"):
        OnlineWeights([])
    with pytest.raises(ValueError, match="target_dims"):
        OnlineWeights([carol.TransitionModel(3, 1, target_dims=[0]), carol.TransitionModel(3, 1, target_dims=[1])])


class SwitchingLine(gym.Env[np.ndarray, np.ndarray]):
    """A point on a line, s' = s + g a, with g = 1 for the first `switch` steps of an episode and 2 after."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def __init__(self, switch: int = 40, length: int = 100) -> None:
        self.switch, self.length, self.t, self.s = switch, length, 0, np.zeros(1, dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.t, self.s = 0, np.zeros(1, dtype=np.float32)
        return self.s.copy(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        gain = 1.0 if self.t < self.switch else 2.0
        self.s = (self.s + gain * np.clip(action, -1, 1)).astype(np.float32)
        self.t += 1
        return self.s.copy(), 0.0, False, self.t >= self.length, {}


def constant_source(env: gym.Env, action: float, name: str, model: carol.TransitionModel) -> carol.Source:
    """A PPO source whose mean action is `action` everywhere, with transition model `model`."""
    ppo = PPO("MlpPolicy", env, seed=0)
    head = ppo.policy.action_net
    assert isinstance(head, torch.nn.Linear)
    with torch.no_grad():
        head.weight.zero_()
        head.bias.fill_(action)
    return carol.Source(name, ppo, model)


def test_the_wrapper_and_mixture_policy_follow_the_switch_in_an_episode() -> None:
    env = SwitchingLine()
    models = [linear_model(1.0), linear_model(2.0)]
    sources = [constant_source(env, 0.5, "slow", models[0]), constant_source(env, 1.0, "fast", models[1])]
    online, replay = OnlineWeights(models, 0.1, half_life=5.0), OnlineWeights(models, 0.1, half_life=5.0)
    wrapped, policy = OnlineWeightsWrapper(env, online), MixturePolicy(sources, online)
    obs, info = wrapped.reset(seed=0)
    trace, done = [info[INFO_KEY]], False
    while not done:
        weights = trace[-1]
        action = policy(obs)
        np.testing.assert_allclose(action, 0.5 * weights[0] + 1.0 * weights[1], rtol=1e-6)
        next_obs, _, terminated, truncated, info = wrapped.step(action)
        np.testing.assert_allclose(info[INFO_KEY], replay.update(obs, action, next_obs), rtol=1e-12)
        trace.append(info[INFO_KEY])
        obs, done = next_obs, terminated or truncated
    trace_a = np.stack(trace)
    np.testing.assert_array_equal(trace_a[0], [0.5, 0.5])
    assert trace_a[env.switch, 0] > 0.9 and trace_a[-1, 1] > 0.9  # the slow source's dynamics, then the fast one's
    _, info = wrapped.reset(seed=1)
    np.testing.assert_array_equal(info[INFO_KEY], [0.5, 0.5])


def test_the_discrete_mixture_takes_the_argmax_of_the_weighted_q_values(dqn_source: Callable[..., Any]) -> None:
    sources = [dqn_source((1.0, 0.0), seed=1), dqn_source((0.0, 1.0), seed=2)]
    online = OnlineWeights([carol.TransitionModel(4, 1, n_discrete_actions=2) for _ in sources], 0.1)
    policy = MixturePolicy(sources, online)
    obs = np.zeros(4, dtype=np.float32)
    for errors, source in (([0.0, 1e300], sources[0]), ([1e300, 0.0], sources[1])):
        online.observe_errors(errors)
        online_weights = online.weights
        assert online_weights.max() == 1.0
        assert int(policy(obs)) == int(source.model.predict(obs, deterministic=True)[0])
        online.reset()


def test_the_mixture_needs_one_weight_per_source(ppo_source: Callable[..., Any]) -> None:
    with pytest.raises(ValueError, match="online weights"):
        MixturePolicy([ppo_source(0.1)], OnlineWeights([carol.TransitionModel(3, 1)] * 2))
