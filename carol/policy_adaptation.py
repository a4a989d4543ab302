"""Algorithm 1 (policy-based CARoL) and CARoL+ on top of SB3 PPO."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import RolloutBufferSamples, Schedule
from stable_baselines3.common.utils import explained_variance
from stable_baselines3.common.vec_env import VecEnv
from torch.nn import functional as F
from tqdm.auto import tqdm

from carol.algorithm import CarolAlgorithm, LossLog, adapt_target
from carol.knowledge import Source, SourceWeights
from carol.losses import Divergence, weighted_policy_loss
from carol.metrics import EpisodeTracker, MetricsCallback, StepTrackerCallback, iteration_metrics

__all__ = ["CarolPPO", "adapt_policy"]


@dataclass
class _PPOLog:
    """PPO's own loss logs of one ``train()`` call (``approx_kl``: the last epoch's)."""

    entropy: list[float] = field(default_factory=list)
    policy_gradient: list[float] = field(default_factory=list)
    value: list[float] = field(default_factory=list)
    clip_fraction: list[float] = field(default_factory=list)
    approx_kl: list[np.ndarray] = field(default_factory=list)


def _scheduled(setting: float | Schedule, progress_remaining: float) -> float:
    """A PPO setting at ``progress_remaining`` (SB3's ``_setup_model`` makes every such setting a schedule)."""
    assert callable(setting)
    return setting(progress_remaining)


def _array_obs(obs: object) -> np.ndarray:
    """A batch of observations of a Box or Discrete space, the kind a RolloutBuffer holds."""
    assert isinstance(obs, np.ndarray)
    return obs


def _source_policy(source: Source) -> ActorCriticPolicy:
    """The source's policy (its type is checked by :class:`~carol.algorithm.CarolAlgorithm`)."""
    assert isinstance(source.model.policy, ActorCriticPolicy)
    return source.model.policy


class CarolPPO(CarolAlgorithm, PPO):
    """PPO whose update minimises ``rl_coef * L_PPO + knowledge_coef * L_P`` (eq. 5).

    ``rl_coef=0`` is CARoL (Algorithm 1: only the weighted divergence to the sources); ``rl_coef>0`` is
    CARoL+ (Remark 1); no sources with ``rl_coef=1`` is plain PPO. ``divergence`` picks D: ``"kl"`` (exact
    KL(pi_i || pi_g), default) or ``"softmax"`` (eq. 6, with ``divergence_temperature`` T on the source
    outputs; not eq. 4's temperature of the weights). ``sources``, ``weights``,
    ``knowledge_coef`` and ``rl_coef`` as in :class:`~carol.algorithm.CarolAlgorithm`; the rest goes to PPO.
    Saved zips are plain PPO zips.
    """

    source_policy = ActorCriticPolicy
    source_requirement = "policy-based CARoL needs PPO/A2C"
    adapt_description = "CARoL policy adaptation"
    default_net_arch, default_learning_rate = (32, 32), 1e-3
    carol_settings = ("divergence", "divergence_temperature")

    def __init__(
        self,
        policy: str | type[ActorCriticPolicy],
        env: gym.Env | VecEnv | str,
        *,
        divergence: Divergence = "kl",
        divergence_temperature: float = 1.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, **kwargs)
        # CARoL: the divergence D of eq. 5.
        if divergence not in ("kl", "softmax"):
            raise ValueError(f"divergence must be 'kl' or 'softmax', got {divergence!r}")
        if divergence == "softmax" and isinstance(self.action_space, spaces.Box) and self.action_space.shape[-1] < 2:
            raise ValueError("the eq. 6 softmax divergence is identically zero for a 1-D action; use 'kl'")
        self.divergence, self.divergence_temperature = divergence, float(divergence_temperature)

    def knowledge_loss(self, obs: th.Tensor) -> th.Tensor:
        """L_P on a batch of observations; gradients reach only the target policy."""
        sources, weights = self.carol.contributing()
        with th.no_grad():
            source_dists = [_source_policy(src).get_distribution(obs) for src in sources]
        return weighted_policy_loss(
            source_dists,
            self.policy.get_distribution(obs),
            weights.to(obs.device),
            kind=self.divergence,
            temperature=self.divergence_temperature,
        )

    def train(self) -> None:
        """PPO.train with the CARoL knowledge term added (changes marked ``# CARoL:``)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = _scheduled(self.clip_range, self._current_progress_remaining)
        clip_range_vf = None
        if self.clip_range_vf is not None:
            clip_range_vf = _scheduled(self.clip_range_vf, self._current_progress_remaining)
        log = _PPOLog()
        carol_log = LossLog()  # CARoL: extra logs

        continue_training = True
        for epoch in range(self.n_epochs):
            log.approx_kl = []
            for rollout_data in self.rollout_buffer.get(self.batch_size):
                loss, approx_kl_div = self._minibatch_loss(rollout_data, clip_range, clip_range_vf, log, carol_log)
                if self.target_kl is not None and approx_kl_div > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {approx_kl_div:.2f}")
                    break

                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()

            self._n_updates += 1
            if not continue_training:
                break

        self._record_ppo_log(log, loss, clip_range, clip_range_vf)
        # CARoL: knowledge/RL loss for logs and per-iteration metrics.
        self._record_carol_losses(carol_log)

    def _minibatch_loss(
        self,
        rollout_data: RolloutBufferSamples,
        clip_range: float,
        clip_range_vf: float | None,
        log: _PPOLog,
        carol_log: LossLog,
    ) -> tuple[th.Tensor, np.ndarray]:
        """PPO's loss on one minibatch (weighted by rl_coef) plus the knowledge term, and the approximate KL."""
        actions = rollout_data.actions
        if isinstance(self.action_space, spaces.Discrete):
            actions = rollout_data.actions.long().flatten()

        values, log_prob, entropy = self.policy.evaluate_actions(rollout_data.observations, actions)
        values = values.flatten()
        advantages = rollout_data.advantages
        if self.normalize_advantage and len(advantages) > 1:
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)

        ratio = th.exp(log_prob - rollout_data.old_log_prob)
        policy_loss_1 = advantages * ratio
        policy_loss_2 = advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
        policy_loss = -th.min(policy_loss_1, policy_loss_2).mean()
        log.policy_gradient.append(policy_loss.item())
        log.clip_fraction.append(th.mean((th.abs(ratio - 1) > clip_range).float()).item())

        if clip_range_vf is None:
            values_pred = values
        else:
            values_pred = rollout_data.old_values + th.clamp(
                values - rollout_data.old_values, -clip_range_vf, clip_range_vf
            )
        value_loss = F.mse_loss(rollout_data.returns, values_pred)
        log.value.append(value_loss.item())

        entropy_loss = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
        log.entropy.append(entropy_loss.item())

        loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
        # CARoL: weight the PPO loss by rl_coef (0 for pure CARoL) and add the knowledge term L_P.
        loss = self._carol_rl_loss(loss, carol_log)
        if self.carol.active:
            loss = self._carol_add_knowledge(loss, self.knowledge_loss(rollout_data.observations), carol_log)

        with th.no_grad():
            log_ratio = log_prob - rollout_data.old_log_prob
            approx_kl_div = th.mean((th.exp(log_ratio) - 1) - log_ratio).cpu().numpy()
        log.approx_kl.append(approx_kl_div)
        return loss, approx_kl_div

    def _record_ppo_log(self, log: _PPOLog, loss: th.Tensor, clip_range: float, clip_range_vf: float | None) -> None:
        """PPO's ``train/*`` records of one ``train()`` call."""
        explained_var = explained_variance(self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten())
        self.logger.record("train/entropy_loss", np.mean(log.entropy))
        self.logger.record("train/policy_gradient_loss", np.mean(log.policy_gradient))
        self.logger.record("train/value_loss", np.mean(log.value))
        self.logger.record("train/approx_kl", np.mean(log.approx_kl))
        self.logger.record("train/clip_fraction", np.mean(log.clip_fraction))
        self.logger.record("train/loss", loss.item())
        self.logger.record("train/explained_variance", explained_var)
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)

    def adapt(
        self,
        iterations: int,
        *,
        episodes_per_iteration: int | None = None,
        callback: MetricsCallback | None = None,
        progress_bar: bool = False,
        desc: str | None = None,
        reset_num_timesteps: bool = True,
    ) -> CarolPPO:
        """Run ``iterations`` of collect-then-update (Algorithm 1's outer loop).

        Each iteration collects ``episodes_per_iteration`` complete episodes with the current policy (with
        several envs, unfinished episodes continue into the next iteration), or ``n_steps`` per env when
        None, then runs :meth:`train`. ``callback`` gets one metrics dict per iteration; ``desc`` labels the
        progress bar (default ``adapt_description``).
        """
        if iterations < 1 or (episodes_per_iteration is not None and episodes_per_iteration < 1):
            raise ValueError("iterations and episodes_per_iteration must be >= 1")
        tracker = EpisodeTracker(self.n_envs)
        _, sb3_callback = self._setup_learn(
            iterations * self.n_steps * self.n_envs, StepTrackerCallback(tracker), reset_num_timesteps, "CarolPPO"
        )
        sb3_callback.on_training_start(locals(), globals())
        assert self.env is not None
        with tqdm(total=iterations, desc=desc or self.adapt_description, disable=not progress_bar) as bar:
            for iteration in range(1, iterations + 1):
                if episodes_per_iteration is None:
                    if not self.collect_rollouts(self.env, sb3_callback, self.rollout_buffer, self.n_steps):
                        break
                else:
                    self._collect_episodes(self.env, episodes_per_iteration, tracker)
                self._current_progress_remaining = 1.0 - iteration / iterations
                self.train()
                self.logger.dump(step=self.num_timesteps)
                metrics = iteration_metrics(iteration, self.num_timesteps, tracker, tracker.pop_returns(), self.carol)
                bar.update(1)
                bar.set_postfix(reward=f"{metrics['mean_reward']:.1f}")
                if callback is not None and callback(metrics) is False:
                    break
        sb3_callback.on_training_end()
        return self

    def _collect_episodes(self, env: VecEnv, n_episodes: int, tracker: EpisodeTracker) -> None:
        """``collect_rollouts`` until ``n_episodes`` episodes end; replaces ``self.rollout_buffer``."""
        self.policy.set_training_mode(False)
        if self.use_sde:
            self.policy.reset_noise(env.num_envs)
        steps: list[tuple[Any, ...]] = []
        finished = 0
        while finished < n_episodes:
            last_obs = _array_obs(self._last_obs)
            with th.no_grad():
                actions, values, log_probs = self.policy(th.as_tensor(last_obs, device=self.device))
            actions = actions.cpu().numpy()
            clipped_actions = actions
            if isinstance(self.action_space, spaces.Box):
                if self.policy.squash_output:
                    clipped_actions = self.policy.unscale_action(clipped_actions)
                else:
                    clipped_actions = np.clip(actions, self.action_space.low, self.action_space.high)
            new_obs, rewards, dones, infos = env.step(clipped_actions)
            self.num_timesteps += env.num_envs
            self._update_info_buffer(infos, dones)
            finished += tracker.update(rewards, dones)
            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.reshape(-1, 1)
            for idx, done in enumerate(dones):  # bootstrap time-outs with the value function, as SB3 does
                if (
                    done
                    and infos[idx].get("terminal_observation") is not None
                    and infos[idx].get("TimeLimit.truncated", False)
                ):
                    terminal_obs = self.policy.obs_to_tensor(infos[idx]["terminal_observation"])[0]
                    with th.no_grad():
                        rewards[idx] += self.gamma * self.policy.predict_values(terminal_obs)[0]
            steps.append((last_obs, actions, rewards, self._last_episode_starts, values, log_probs))
            self._last_obs, self._last_episode_starts = _array_obs(new_obs), dones
        self.rollout_buffer = self._episode_buffer(steps, env.num_envs, _array_obs(self._last_obs), dones)

    def _episode_buffer(
        self, steps: list[tuple[Any, ...]], n_envs: int, last_obs: np.ndarray, dones: np.ndarray
    ) -> RolloutBuffer:
        """A RolloutBuffer of exactly ``steps``, its returns and advantages bootstrapped from ``last_obs``."""
        buffer = RolloutBuffer(
            len(steps),
            self.observation_space,
            self.action_space,
            device=self.device,
            gamma=self.gamma,
            gae_lambda=self.gae_lambda,
            n_envs=n_envs,
        )
        for step in steps:
            buffer.add(*step)
        with th.no_grad():
            last_values = self.policy.predict_values(th.as_tensor(last_obs, device=self.device))
        buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)
        return buffer


def adapt_policy(
    env: gym.Env | VecEnv,
    sources: Sequence[Source],
    weights: SourceWeights | None,
    *,
    iterations: int,
    episodes_per_iteration: int | None = None,
    **options: Any,
) -> CarolPPO:
    """:func:`~carol.algorithm.adapt_target` with :class:`CarolPPO`: ``iterations`` of Algorithm 1.

    Defaults follow the paper's off-road setup (a {32, 32} actor and critic, lr 1e-3); ``episodes_per_iteration``
    as in :meth:`CarolPPO.adapt`. ``options``: CarolPPO's settings (``divergence``, ``divergence_temperature``),
    ``net_arch``, ``learning_rate``, ``rl_coef`` (1 gives CARoL+), ``knowledge_coef``, ``seed``, ``callback``,
    ``progress_bar``, ``desc`` as in ``adapt_target``, and PPO's own arguments.
    """
    episodes = {"episodes_per_iteration": episodes_per_iteration}
    return adapt_target(CarolPPO, env, sources, weights, iterations, adapt_options=episodes, **options)
