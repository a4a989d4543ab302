"""Algorithm 1 (policy-based CARoL) on Gymnasium's Pendulum: PPO sources at g = 5 and 15, weights on g = 12,
CARoL against each source's own policy (SK), paired by evaluation seed.

    python docs/examples/pendulum_ppo.py      # tests/carol/test_examples.py runs it tiny

adapt_policy's defaults are the off-road project's (offroad_sim.adapt): a {32, 32} target at lr 1e-3,
exact-KL divergence, 10 iterations x 8 episodes.
"""

from __future__ import annotations

import gymnasium as gym
from _common import compare_with_sk  # docs/examples/_common.py
from stable_baselines3 import PPO

import carol


def make_source(g: float, steps: int, seed: int = 0) -> carol.Source:
    """A PPO policy trained for `steps` env steps on Pendulum(g) and its transition model (5000 random steps)."""
    env = gym.make("Pendulum-v1", g=g)
    policy = PPO("MlpPolicy", env, seed=seed).learn(steps)
    data = carol.collect_transitions(env, 5000, seed=seed)
    model, report = carol.fit_transition_model(data.obs, data.actions, data.next_obs, seed=seed)
    print(f"g={g:g}: held-out error {report.val_error_normalized:.3f} (eq. 3's normalised scale)")
    return carol.Source(f"g={g:g}", policy, model)  # carol.save_source(src, dir) / carol.load_source(dir)


def main(source_steps: int = 200_000, iterations: int = 10, eval_seeds: range = range(1000, 1010)) -> dict:
    sources = [make_source(g, source_steps) for g in (5.0, 15.0)]
    target = gym.make("Pendulum-v1", g=12.0)
    context = carol.collect_transitions(target, 1_000, seed=1)  # 5 episodes of random actions
    weights = carol.context_weights([s.transition_model for s in sources], context)
    adapted = carol.adapt_policy(target, sources, weights, iterations=iterations, episodes_per_iteration=8,
                                 callback=print)  # CARoL; rl_coef=1.0 gives CARoL+  # fmt: skip
    adapted.save("adapted.zip")  # a plain PPO zip: PPO.load("adapted.zip").predict(obs)
    ours, sk = compare_with_sk(adapted, sources, target, list(eval_seeds))
    return {"weights": weights, "carol": ours, "sk": sk}


if __name__ == "__main__":
    main()
