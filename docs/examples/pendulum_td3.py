"""Algorithm 3 (actor-critic CARoL) on Gymnasium's Pendulum: TD3 sources at g = 4 and 16, their weights on four
targets in between, then CARoL+ on g = 12 against each source's own policy (SK), paired by evaluation seed.

    python docs/examples/pendulum_td3.py      # minutes on one CPU core; tests/carol/test_examples.py runs it tiny

The settings are benchmarks/carol_pendulum.py's: TD3 sources with {64, 64} networks, a {48, 96, 48} target at
lr 1e-3 after 500 random steps, Gaussian exploration 0.1, beta = 1.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from _common import compare_with_sk  # docs/examples/_common.py
from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise

import carol

SOURCE_G = (4.0, 16.0)
TARGET_G = (6.0, 8.0, 12.0, 14.0)


def make_source(g: float, steps: int, seed: int = 0) -> carol.Source:
    """A TD3 policy trained for `steps` env steps on Pendulum(g) and its transition model (5000 random steps)."""
    env = gym.make("Pendulum-v1", g=g)
    noise = NormalActionNoise(np.zeros(1), 0.1 * np.ones(1))
    policy = TD3("MlpPolicy", env, seed=seed, learning_starts=min(1000, steps), action_noise=noise,
                 policy_kwargs={"net_arch": [64, 64]}).learn(steps)  # fmt: skip
    data = carol.collect_transitions(env, 5000, seed=seed)  # random actions; data.episode_lengths: 25 x 200
    model, _ = carol.fit_transition_model(data.obs, data.actions, data.next_obs, epochs=60, seed=seed)
    return carol.Source(f"g={g:g}", policy, model)


def main(source_steps: int = 10_000, adapt_steps: int = 8_000, eval_seeds: range = range(1000, 1010)) -> dict:
    sources = [make_source(g, source_steps) for g in SOURCE_G]
    models = [s.transition_model for s in sources]
    weights = {}
    for g in TARGET_G:  # context: 5 episodes of random actions on each target
        data = carol.collect_transitions(gym.make("Pendulum-v1", g=g), 1000, seed=1)
        weights[g] = carol.context_weights(models, data)  # eqs. 3-4: mean, normalised errors, T = 0.1
        interval = carol.weight_interval(models, data)  # 90% bootstrap over data's 5 episodes
        print(f"target g={g:g}: weights {np.round(weights[g], 3)}, 90% intervals {np.round(interval, 3).tolist()}")

    target = gym.make("Pendulum-v1", g=12.0)
    adapted = carol.adapt_actor_critic(target, sources, weights[12.0], total_timesteps=adapt_steps, rl_coef=1.0,
                                       learning_rate=1e-3, learning_starts=500, beta=1.0, seed=0)  # fmt: skip
    # every method plays the same reset seeds: the differences pair by seed
    plus, sk = compare_with_sk(adapted, sources, target, list(eval_seeds), label="CARoL+")
    return {"weights": weights, "carol_plus": plus, "sk": sk}


if __name__ == "__main__":
    main()
