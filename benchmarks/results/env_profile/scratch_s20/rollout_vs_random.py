"""Scratch (session 20): one process, two envs on grass, in interleaved 1,024-step chunks: RolloutActor.collect
with the fresh PPO policy of the training recipe against OffroadNavEnv.step with uniform random actions (the
pure env rate's workload). Prints both rates and their ratio, then the policy kernel's and the clip's cost in
a warm loop.

    PYTHONPATH=. python benchmarks/results/env_profile/scratch_s20/rollout_vs_random.py [chunks]
"""

import sys
import time
import timeit

import numpy as np
import torch
from stable_baselines3.common.monitor import Monitor

from offroad_sim.env import OffroadNavEnv
from offroad_sim.training.config import TrainConfig
from offroad_sim.training.loop import new_model
from offroad_sim.training.rollouts import ActorWeights, RolloutActor
from offroad_sim.training.vec_env import make_vec_env

if __name__ == "__main__":
    torch.set_num_threads(1)
    chunks = int(sys.argv[1]) if len(sys.argv) > 1 else 4
    venv = make_vec_env("grass", 1, 0)
    model = new_model(TrainConfig(terrain="grass", timesteps=16384, seed=0, n_envs=1), venv)
    weights = ActorWeights.from_policy(model.policy)
    venv.close()
    actor = RolloutActor(Monitor(OffroadNavEnv(terrain="grass"), info_keywords=("is_success",)), seed=0)
    actor.reset(seed=0)
    random_env = OffroadNavEnv(terrain="grass")
    random_env.reset(seed=1)
    random_env.action_space.seed(1)
    actions = [random_env.action_space.sample() for _ in range(1024 * 8)]
    policy_time = random_time = 0.0
    policy_episodes = random_episodes = k = 0
    for _ in range(chunks):
        start = time.perf_counter()
        rollout = actor.collect(weights, 1024, 0.99)
        policy_time += time.perf_counter() - start
        policy_episodes += len(rollout.episodes)
        start = time.perf_counter()
        for _ in range(1024):
            _, _, terminated, truncated, _ = random_env.step(actions[k % len(actions)])
            k += 1
            if terminated or truncated:
                random_env.reset()
                random_episodes += 1
        random_time += time.perf_counter() - start
    steps = 1024 * chunks
    print(f"policy rollouts {steps / policy_time:.0f} steps/s ({policy_episodes} episodes); random "
          f"{steps / random_time:.0f} steps/s ({random_episodes} episodes); ratio {random_time / policy_time:.3f}")
    obs, noise, space = actor._obs, np.zeros(2, dtype=np.float32), actor.action_space
    action, _, _ = weights.act(obs, noise)
    act = min(timeit.repeat(lambda: weights.act(obs, noise), number=5000, repeat=5)) / 5000 * 1e6
    clip = min(timeit.repeat(lambda: np.clip(action, space.low, space.high), number=5000, repeat=5)) / 5000 * 1e6
    print(f"act {act:.1f} us, clip {clip:.1f} us")
