"""PPO rollouts collected inside the env processes: each worker acts with a numpy copy of the policy.

SB3's loop steps every env from the learner process, one vectorised step at a time: per step the learner
waits for the slowest worker, then runs the policy, then sends the actions, so the env processes sit idle
while the learner works and the learner while they step. Here the learner sends the policy's weights
once per PPO iteration (`ActorWeights`), and every worker (`RolloutActor`, the outermost wrapper of its
env) collects its whole `n_steps` rollout alone: sampling, stepping, resetting and the time-limit
bootstrap happen in the worker. The learner then fills SB3's RolloutBuffer and runs the usual update.

What differs from SB3's collection: the Gaussian noise comes from each actor's own numpy generator
(seeded per env, part of the env snapshot, so resumes stay exact), and the policy runs in float32 numpy
(values and log-probabilities match torch's to float rounding). The algorithm is otherwise the same:
actions clipped to the action space for the env and stored unclipped, V(terminal observation) added as
gamma * V to the reward of a truncated step, returns and advantages by SB3's GAE.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass
from typing import Any, NamedTuple

import gymnasium as gym
import numba
import numpy as np
import torch
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.vec_env import VecEnv
from torch import nn

_ACTIVATIONS = (nn.Tanh, nn.ReLU)
_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


def _layers(modules: list[nn.Module]) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...], type | None]:
    """(W^T per Linear layer, b per Linear layer, the hidden layers' activation) of Linear layers, each
    hidden one followed by the same activation (Tanh or ReLU), the last one by none; TypeError otherwise."""
    weights: list[np.ndarray] = []
    biases: list[np.ndarray] = []
    after: list[type | None] = []
    for child in modules:
        if isinstance(child, nn.Linear):
            weights.append(np.ascontiguousarray(child.weight.detach().numpy().T, dtype=np.float32))
            biases.append(np.ascontiguousarray(child.bias.detach().numpy(), dtype=np.float32))
            after.append(None)
        elif type(child) in _ACTIVATIONS and after and after[-1] is None:
            after[-1] = type(child)
        else:
            raise TypeError(f"rollout actor: unsupported layer {child!r} (Linear, Tanh and ReLU only)")
    hidden = set(after[:-1])
    if not after or after[-1] is not None or len(hidden) > 1 or None in hidden:
        raise TypeError("rollout actor: the MLP must be Linear + one activation per hidden layer, then a Linear head")
    return tuple(weights), tuple(biases), hidden.pop() if hidden else None


@numba.njit(nogil=True, cache=True)
def _mlp(x: np.ndarray, weights: tuple, biases: tuple, relu: bool) -> np.ndarray:
    """The MLP's output for one input vector: activation after every layer but the last."""
    for i in range(len(weights)):
        x = np.dot(x, weights[i]) + biases[i]
        if i < len(weights) - 1:
            x = np.maximum(x, np.float32(0.0)) if relu else np.tanh(x)
    return x


@numba.njit(nogil=True, cache=True)
def _act(obs, policy_weights, policy_biases, value_weights, value_biases, relu, log_std, noise):
    """(action = mean + std * noise, value, log-probability of the action) for one observation."""
    mean = _mlp(obs, policy_weights, policy_biases, relu)
    std = np.exp(log_std)
    action = mean + std * noise
    # torch.distributions.Normal.log_prob, summed over the action dimensions (SB3's DiagGaussian)
    log_prob = np.sum(-((action - mean) ** 2) / (2 * std**2) - log_std - _LOG_SQRT_2PI)
    return action, _mlp(obs, value_weights, value_biases, relu)[0], log_prob


@dataclass(frozen=True)
class ActorWeights:
    """A float32 copy of an SB3 ActorCriticPolicy with a diagonal Gaussian (MlpPolicy on a Box space):
    separate policy and value MLPs over the flattened observation, linear heads, a state-independent
    log standard deviation; evaluated by compiled (numba) kernels, one call per step."""

    policy_weights: tuple[np.ndarray, ...]
    policy_biases: tuple[np.ndarray, ...]
    value_weights: tuple[np.ndarray, ...]
    value_biases: tuple[np.ndarray, ...]
    relu: bool
    """Hidden activation: ReLU when True, else Tanh."""
    log_std: np.ndarray

    @classmethod
    def from_policy(cls, policy: Any) -> ActorWeights:
        """Copy `policy` (an SB3 ActorCriticPolicy); TypeError for a structure this actor cannot run."""
        if not isinstance(policy.features_extractor, FlattenExtractor):
            raise TypeError("rollout actor: the policy must use SB3's FlattenExtractor")
        extractor = policy.mlp_extractor
        pw, pb, p_act = _layers([*extractor.policy_net.children(), policy.action_net])
        vw, vb, v_act = _layers([*extractor.value_net.children(), policy.value_net])
        if None not in (p_act, v_act) and p_act is not v_act:
            raise TypeError("rollout actor: the policy and value MLPs must use the same activation")
        return cls(pw, pb, vw, vb, nn.ReLU in (p_act, v_act),
                   np.ascontiguousarray(policy.log_std.detach().numpy(), dtype=np.float32))  # fmt: skip

    def act(self, obs: np.ndarray, noise: np.ndarray) -> tuple[np.ndarray, float, float]:
        """(action = mean + std * noise, value, log-probability of the action) for one float32 observation."""
        action, value, log_prob = _act(obs, self.policy_weights, self.policy_biases, self.value_weights,
                                       self.value_biases, self.relu, self.log_std, noise)  # fmt: skip
        return action, float(value), float(log_prob)

    def value(self, obs: np.ndarray) -> float:
        """The value head's estimate for one float32 observation."""
        return float(_mlp(obs, self.value_weights, self.value_biases, self.relu)[0])


class Rollout(NamedTuple):
    """One env's `n_steps` transitions (arrays indexed by step) and what the learner needs besides."""

    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    episode_starts: np.ndarray
    values: np.ndarray
    log_probs: np.ndarray
    last_observation: np.ndarray
    last_done: bool
    episodes: list[dict[str, Any]]
    """The Monitor's `episode` entry of every episode that ended, in order."""


class RolloutActor(gym.Wrapper):
    """The outermost wrapper of a training env: it remembers the current observation and collects whole
    rollouts with its own noise generator (`seed`). `snapshot()` captures all of it, the env included."""

    def __init__(self, env: gym.Env, seed: int | list[int]) -> None:
        super().__init__(env)
        self.rng = np.random.default_rng(seed)
        self._obs: np.ndarray | None = None
        self._episode_start = True

    def reset(self, **kwargs):  # gym.Wrapper override: remember the observation
        obs, info = self.env.reset(**kwargs)
        self._obs, self._episode_start = obs, True
        return obs, info

    def step(self, action):  # gym.Wrapper override: remember the observation
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._obs, self._episode_start = obs, False
        return obs, reward, terminated, truncated, info

    def snapshot(self) -> bytes:
        """This actor's complete state as bytes: noise generator, current observation, env (physics, random
        generators, monitor bookkeeping); offroad_sim.training.vec_env.restore_vec_env brings it back."""
        return pickle.dumps(self)

    def collect(self, weights: ActorWeights, n_steps: int, gamma: float) -> Rollout:
        """Act `n_steps` times with `weights`, resetting at episode ends (SB3's VecEnv convention: the
        observation after a done is the next episode's first)."""
        if self._obs is None:
            raise RuntimeError("RolloutActor.collect before the first reset")
        space, obs_space = self.action_space, self.observation_space
        if not (isinstance(space, gym.spaces.Box) and isinstance(obs_space, gym.spaces.Box)):
            raise TypeError(f"RolloutActor.collect needs Box spaces, got {obs_space} and {space}")
        obs_shape, action_dim = obs_space.shape, space.shape[0]
        observations = np.empty((n_steps, *obs_shape), dtype=np.float32)
        actions = np.empty((n_steps, action_dim), dtype=np.float32)
        rewards, starts, values, log_probs = (np.empty(n_steps, dtype=np.float32) for _ in range(4))
        noise = self.rng.standard_normal((n_steps, action_dim), dtype=np.float32)
        episodes = []
        for t in range(n_steps):
            obs = self._obs
            action, value, log_prob = weights.act(obs, noise[t])
            observations[t], actions[t], starts[t] = obs, action, self._episode_start
            values[t], log_probs[t] = value, log_prob
            next_obs, step_reward, terminated, truncated, info = self.env.step(np.clip(action, space.low, space.high))
            reward = float(step_reward)
            if truncated and not terminated:  # bootstrap the cut-off return, as SB3 does for a time-limit truncation
                reward += gamma * weights.value(next_obs)
            rewards[t] = reward
            self._obs, self._episode_start = next_obs, False
            if terminated or truncated:
                episodes.append(info["episode"])
                self.reset()
        last, last_done = self._obs.copy(), self._episode_start  # a reset after the last step: it ended an episode
        return Rollout(observations, actions, rewards, starts, values, log_probs, last, last_done, episodes)


def collect_rollouts(
    algorithm: OnPolicyAlgorithm, env: VecEnv, callback: BaseCallback, buffer: RolloutBuffer, n_steps: int
) -> bool:
    """SB3's `OnPolicyAlgorithm.collect_rollouts`, with every env's `n_steps` collected by its RolloutActor in
    its own process. The callback's `on_step` runs once per vectorised step afterwards, with `num_timesteps`
    advancing as it would have (the progress bar and step-triggered evaluations see the same counts); it
    returning False stops training, as in SB3."""
    algorithm.policy.set_training_mode(False)
    buffer.reset()
    callback.on_rollout_start()
    weights = ActorWeights.from_policy(algorithm.policy)
    rollouts: list[Rollout] = env.env_method("collect", weights, n_steps, algorithm.gamma)
    for name in ("observations", "actions", "rewards", "episode_starts", "values", "log_probs"):
        stacked = np.stack([getattr(r, name) for r in rollouts], axis=1)  # (n_steps, n_envs, ...)
        getattr(buffer, name)[...] = stacked.reshape(getattr(buffer, name).shape)
    buffer.pos, buffer.full = buffer.buffer_size, True
    for _ in range(n_steps):
        algorithm.num_timesteps += env.num_envs
        if not callback.on_step():
            return False
    info_buffer, success_buffer = algorithm.ep_info_buffer, algorithm.ep_success_buffer
    if info_buffer is None or success_buffer is None:
        raise RuntimeError("collect_rollouts before the algorithm's learn() set up its episode buffers")
    for rollout in rollouts:
        info_buffer.extend(rollout.episodes)
        success_buffer.extend(e["is_success"] for e in rollout.episodes if "is_success" in e)
    last_obs = np.stack([r.last_observation for r in rollouts])
    dones = np.array([r.last_done for r in rollouts])
    algorithm._last_obs, algorithm._last_episode_starts = last_obs, dones
    with torch.no_grad():
        last_values = algorithm.policy.predict_values(torch.as_tensor(last_obs, device=algorithm.device))
    buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)
    callback.on_rollout_end()
    return True
