"""carol.blends: a blend that keeps each source's strategy whole, against eq. 5's averaging blend."""

from collections import Counter

import gymnasium as gym
import numpy as np
import pytest

from carol.blends import EpisodeBlend, EpisodeBlendWrapper, gaussian_blend
from carol.knowledge import Source


class _Constant:
    """A stand-in policy that always outputs one action."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (3,))
    action_space = gym.spaces.Box(-1.0, 1.0, (2,))

    def __init__(self, action):
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, obs, deterministic=True):
        return self.action.copy(), None


CLIMB, DETOUR = np.array([0.8, 0.9]), np.array([0.8, -0.9])  # opposite steering: over the ridge or around it


def _sources():
    return [Source("climb", _Constant(CLIMB)), Source("detour", _Constant(DETOUR))]


def test_the_gaussian_blend_averages_two_strategies_into_neither():
    action = gaussian_blend(_sources(), [0.5, 0.5], np.zeros(3))
    np.testing.assert_allclose(action, [0.8, 0.0], atol=1e-6)


def test_the_episode_blend_keeps_one_strategy_per_episode():
    blend = EpisodeBlend(_sources(), [0.5, 0.5], seed=3)
    obs = np.zeros(3)
    for episode in range(50):
        blend.begin_episode(episode)
        actions = np.array([blend(obs) for _ in range(5)])
        assert any(np.allclose(actions, s, atol=1e-6) for s in (CLIMB, DETOUR))
        assert not np.allclose(actions[0], [0.8, 0.0], atol=0.1)


def test_sources_are_drawn_in_the_proportions_of_the_weights():
    blend = EpisodeBlend(_sources(), [0.3, 0.7], seed=0)
    counts = Counter(blend.begin_episode(s) for s in range(4000))
    assert abs(counts[0] / 4000 - 0.3) < 0.03
    one_hot = EpisodeBlend(_sources(), [0.0, 1.0], seed=0)
    assert {one_hot.begin_episode(s) for s in range(100)} == {1}


def test_the_draw_depends_only_on_the_seeds():
    a, b = EpisodeBlend(_sources(), [0.5, 0.5], seed=1), EpisodeBlend(_sources(), [0.5, 0.5], seed=1)
    draws = [a.begin_episode(s) for s in range(30)]
    assert draws == [b.begin_episode(s) for s in reversed(range(30))][::-1]
    assert draws != [EpisodeBlend(_sources(), [0.5, 0.5], seed=2).begin_episode(s) for s in range(30)]


def test_the_wrapper_draws_at_every_reset():
    class _Env(gym.Env):
        observation_space = _Constant.observation_space
        action_space = _Constant.action_space

        def reset(self, *, seed=None, options=None):
            return np.zeros(3, dtype=np.float32), {}

    blend = EpisodeBlend(_sources(), [0.5, 0.5], seed=0)
    env = EpisodeBlendWrapper(_Env(), blend)
    for seed in range(10):
        _, info = env.reset(seed=seed)
        assert info["blend_source"] == blend.current == EpisodeBlend(_sources(), [0.5, 0.5]).begin_episode(seed)


@pytest.mark.parametrize("weights", [[0.5], [0.7, 0.7], [-0.1, 1.1], [np.nan, 1.0]])
def test_bad_weights_are_refused(weights):
    with pytest.raises(ValueError):
        EpisodeBlend(_sources(), weights)
    with pytest.raises(RuntimeError):
        EpisodeBlend(_sources(), [0.5, 0.5]).predict(np.zeros(3))
