"""Algorithm 2 (value-based CARoL) on Gymnasium's CartPole: DQN sources with pole half-lengths 0.25 and 1.0 m,
weights on 0.75 m, CARoL against each source's own policy (SK), paired by evaluation seed.

    python docs/examples/cartpole_dqn.py      # tests/carol/test_examples.py runs it tiny

adapt_value's defaults: a {32, 32} target at lr 1e-3, SB3's DQN otherwise. Discrete actions: the transition
model one-hot encodes them (n_discrete_actions).
"""

from __future__ import annotations

import gymnasium as gym
from _common import compare_with_sk  # docs/examples/_common.py
from stable_baselines3 import DQN

import carol


def make_cartpole(length: float) -> gym.Env:
    """CartPole-v1 with a pole of half-length `length` (m; Gymnasium's is 0.5), its mass unchanged."""
    env = gym.make("CartPole-v1")
    cart = env.unwrapped
    cart.length, cart.polemass_length = length, cart.masspole * length  # type: ignore[attr-defined]
    return env


def make_source(length: float, steps: int, seed: int = 0) -> carol.Source:
    """A DQN policy trained for `steps` env steps and its transition model (5000 random steps)."""
    env = make_cartpole(length)
    policy = DQN("MlpPolicy", env, seed=seed, learning_starts=min(1000, steps)).learn(steps)
    data = carol.collect_transitions(env, 5000, seed=seed)
    model, _ = carol.fit_transition_model(data.obs, data.actions, data.next_obs, n_discrete_actions=2, seed=seed)
    return carol.Source(f"l={length:g}", policy, model)


def main(source_steps: int = 50_000, adapt_steps: int = 20_000, eval_seeds: range = range(1000, 1010)) -> dict:
    sources = [make_source(length, source_steps) for length in (0.25, 1.0)]
    target = make_cartpole(0.75)
    context = carol.collect_transitions(target, 1_000, seed=1)
    weights = carol.context_weights([s.transition_model for s in sources], context)
    interval = carol.weight_interval([s.transition_model for s in sources], context)  # over its episodes
    print(f"weights {weights.round(3)}, 90% intervals {interval.round(3).tolist()}")
    adapted = carol.adapt_value(target, sources, weights, total_timesteps=adapt_steps)
    ours, sk = compare_with_sk(adapted, sources, target, list(eval_seeds))
    return {"weights": weights, "carol": ours, "sk": sk}


if __name__ == "__main__":
    main()
