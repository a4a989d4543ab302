"""Algorithm 3 (actor-critic CARoL) and CARoL+ on top of SB3 TD3, with TD3 or SAC sources."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy
from torch.nn import functional as F

from carol.algorithm import CarolAlgorithm, LossLog, adapt_target
from carol.knowledge import Source, SourceWeights
from carol.losses import ActionDivergence, weighted_action_loss, weighted_critic_loss

__all__ = ["CarolTD3", "adapt_actor_critic", "source_actor", "source_critic"]

CriticChoice = Literal["auto", "first", "min"]


def source_actor(model: BaseAlgorithm) -> Callable[[th.Tensor], th.Tensor]:
    """Deterministic action in [-1, 1] of a TD3 actor or a SAC actor (mean action, squashed)."""
    policy = _actor_critic_policy(model)
    if isinstance(policy, SACPolicy):
        return lambda obs: policy.actor(obs, deterministic=True)
    return policy.actor


def source_critic(model: BaseAlgorithm, critic: CriticChoice = "auto") -> Callable[[th.Tensor, th.Tensor], th.Tensor]:
    """Q(s, a) of a source's twin critics: the first one, or the min of the twins.

    ``"auto"`` follows the source algorithm's own actor loss: the first critic for TD3, the min for SAC.
    """
    policy = _actor_critic_policy(model)
    if critic == "auto":
        critic = "min" if isinstance(policy, SACPolicy) else "first"
    if critic == "first":
        return policy.critic.q1_forward
    if critic == "min":
        return lambda obs, act: th.min(th.cat(policy.critic(obs, act), dim=1), dim=1, keepdim=True).values
    raise ValueError(f"critic must be 'auto', 'first' or 'min', got {critic!r}")


def _actor_critic_policy(model: BaseAlgorithm) -> TD3Policy | SACPolicy:
    """The policy of a TD3 or SAC model; TypeError for another model."""
    if not isinstance(model.policy, TD3Policy | SACPolicy):
        raise TypeError(f"a source actor and critic need TD3/SAC, got {type(model).__name__}")
    return model.policy


class CarolTD3(CarolAlgorithm, TD3):
    """TD3 whose actor minimises ``rl_coef * L_TD3 + knowledge_coef * (L_P + beta * L_C)`` (eqs. 5, 9, 10).

    L_P compares deterministic actions with ``action_divergence`` (``"mse"`` default, or eq. 6 ``"softmax"``
    with ``divergence_temperature`` on the source actions); L_C uses the frozen source critics at the target's
    action. Scale: L_P is in squared action units (at most 4 per action dim in SB3's [-1, 1] actions); L_C is
    ``-sum_i w_i Q_i`` in the sources' return units (on Pendulum about 130-160), but only its slope reaches the
    actor: its gradient is ``-beta sum_i w_i dQ_i/da``, which grows linearly with the reward scale, so ``beta``
    should shrink by the factor the rewards grow (beta = 1 on Pendulum's rewards in
    benchmarks/carol_pendulum.py). Each ``train()`` logs both terms, ``train/action_loss`` and
    ``train/source_critic_loss``, and hands their means to the callback as ``action_loss`` and
    ``source_critic_loss``. ``rl_coef=0`` is CARoL (Algorithm 3: no
    parameterised critic is trained and the actor is updated every gradient step); ``rl_coef>0`` adds the
    TD3 critic and actor losses (CARoL+, with TD3's delayed actor updates); no sources with ``rl_coef=1``
    is plain TD3. States come from the replay buffer of states the target visited. ``sources``, ``weights``,
    ``knowledge_coef`` and ``rl_coef`` as in :class:`~carol.algorithm.CarolAlgorithm`; the rest goes to TD3.
    Saved zips are plain TD3 zips.
    """

    source_policy = (TD3Policy, SACPolicy)
    source_requirement = "actor-critic CARoL needs TD3/SAC"
    adapt_description = "CARoL actor-critic adaptation"
    default_net_arch, default_learning_rate = (48, 96, 48), 4e-4
    carol_settings = ("beta", "action_divergence", "divergence_temperature", "critic_choice")
    loss_terms = ("action_loss", "source_critic_loss")

    def __init__(
        self,
        policy: str | type[TD3Policy],
        env: gym.Env | VecEnv | str,
        *,
        beta: float = 1.0,
        action_divergence: ActionDivergence = "mse",
        divergence_temperature: float = 1.0,
        critic: CriticChoice = "auto",
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, **kwargs)
        # CARoL: the weight of L_C, the divergence of L_P and which source critic L_C uses.
        if beta < 0:
            raise ValueError(f"beta must be >= 0, got {beta}")
        if action_divergence not in ("mse", "softmax"):
            raise ValueError(f"action_divergence must be 'mse' or 'softmax', got {action_divergence!r}")
        if (
            action_divergence == "softmax"
            and isinstance(self.action_space, gym.spaces.Box)
            and self.action_space.shape[-1] < 2
        ):
            raise ValueError("the eq. 6 softmax divergence is identically zero for a 1-D action; use 'mse'")
        if critic not in ("auto", "first", "min"):
            raise ValueError(f"critic must be 'auto', 'first' or 'min', got {critic!r}")
        self.beta, self.action_divergence = float(beta), action_divergence
        self.divergence_temperature = float(divergence_temperature)
        self.critic_choice: CriticChoice = critic

    def knowledge_loss(self, obs: th.Tensor, actions: th.Tensor | None = None) -> tuple[th.Tensor, th.Tensor]:
        """(L_P, L_C) at the target actor's actions; gradients reach only the target actor."""
        sources, weights = self.carol.contributing()
        weights = weights.to(obs.device)
        actions = self.actor(obs) if actions is None else actions
        with th.no_grad():
            source_actions = [source_actor(src.model)(obs) for src in sources]
        policy_loss = weighted_action_loss(
            source_actions, actions, weights, kind=self.action_divergence, temperature=self.divergence_temperature
        )
        critics = [source_critic(src.model, self.critic_choice) for src in sources]
        critic_loss = weighted_critic_loss([q(obs, actions) for q in critics], weights)
        return policy_loss, critic_loss

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """TD3.train with the CARoL actor loss (changes marked ``# CARoL:``)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])

        actor_losses, critic_losses = [], []
        carol_log = LossLog()  # CARoL: extra logs
        assert self.replay_buffer is not None
        for _ in range(gradient_steps):
            self._n_updates += 1
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            # CARoL: the target's own critic is trained only for CARoL+ (pure CARoL uses the source critics).
            if self.carol.rl_coef > 0:
                critic_losses.append(self._train_critic(replay_data))
            # CARoL: without the RL loss the actor is updated every step (no critic to wait for).
            if self.carol.rl_coef == 0 or self._n_updates % self.policy_delay == 0:
                actor_losses.append(self._train_actor(replay_data.observations, carol_log))

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if len(actor_losses) > 0:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
        if critic_losses:  # CARoL: no critic loss in pure CARoL
            self.logger.record("train/critic_loss", np.mean(critic_losses))
        # CARoL: knowledge/RL loss for logs and per-episode metrics.
        self._record_carol_losses(carol_log)

    def _train_critic(self, replay_data: ReplayBufferSamples) -> float:
        """One step of TD3's twin-critic update (clipped double Q, target policy smoothing); the loss."""
        discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma
        with th.no_grad():
            noise = replay_data.actions.clone().data.normal_(0, self.target_policy_noise)
            noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
            next_actions = (self.actor_target(replay_data.next_observations) + noise).clamp(-1, 1)
            next_q_values = th.cat(self.critic_target(replay_data.next_observations, next_actions), dim=1)
            next_q_values, _ = th.min(next_q_values, dim=1, keepdim=True)
            target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values

        current_q_values = self.critic(replay_data.observations, replay_data.actions)
        critic_loss = sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
        assert isinstance(critic_loss, th.Tensor)
        self.critic.optimizer.zero_grad()
        critic_loss.backward()
        self.critic.optimizer.step()
        return critic_loss.item()

    def _train_actor(self, obs: th.Tensor, carol_log: LossLog) -> float:
        """One actor step on ``rl_coef * L_TD3 + knowledge_coef * (L_P + beta * L_C)`` and the target updates."""
        actions_pi = self.actor(obs)
        actor_loss = th.zeros((), device=self.device)
        if self.carol.rl_coef > 0:
            rl_loss = -self.critic.q1_forward(obs, actions_pi).mean()
            actor_loss = self._carol_rl_loss(rl_loss, carol_log)
        # CARoL: add knowledge_coef * (L_P + beta * L_C), eq. 10.
        if self.carol.active:
            policy_loss, source_critic_loss = self.knowledge_loss(obs, actions_pi)
            carol_log.terms["action_loss"].append(policy_loss.item())
            carol_log.terms["source_critic_loss"].append(source_critic_loss.item())
            knowledge_loss = policy_loss + self.beta * source_critic_loss
            actor_loss = self._carol_add_knowledge(actor_loss, knowledge_loss, carol_log)

        self.actor.optimizer.zero_grad()
        actor_loss.backward()
        self.actor.optimizer.step()

        polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
        polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
        polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
        polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)
        return actor_loss.item()


def adapt_actor_critic(
    env: gym.Env | VecEnv,
    sources: Sequence[Source],
    weights: SourceWeights | None,
    *,
    total_timesteps: int,
    exploration_std: float = 0.1,
    action_noise: ActionNoise | None = None,
    **options: Any,
) -> CarolTD3:
    """:func:`~carol.algorithm.adapt_target` with :class:`CarolTD3`: Algorithm 3 for ``total_timesteps`` env steps.

    Defaults follow the paper's LunarLander setup (target actor/critic {48, 96, 48}, lr 4e-4, as
    experiments/lunarlander runs it) and SB3's TD3 otherwise (``learning_starts=100``). The Pendulum benchmark
    (benchmarks/carol_pendulum.py) passes ``learning_rate=1e-3`` and ``learning_starts=500``: the settings of
    its 8000-step budget on a 1-D action, kept apart from the paper's LunarLander defaults (docs/carol.md's
    Pendulum example uses them). Exploration is Gaussian with ``exploration_std`` (in [-1, 1] action units)
    unless ``action_noise`` (an SB3 ``ActionNoise``) is given. ``weights=None`` only with no sources (LfS).
    ``options``: CarolTD3's settings (``beta``, ``action_divergence``, ``divergence_temperature``, ``critic``),
    ``net_arch``, ``learning_rate``, ``rl_coef`` (> 0 gives CARoL+), ``knowledge_coef``, ``seed``, ``callback``,
    ``progress_bar``, ``desc`` as in ``adapt_target``, and TD3's own arguments.
    """
    n_act = gym.spaces.flatdim(env.action_space)
    if action_noise is None and exploration_std > 0:
        action_noise = NormalActionNoise(np.zeros(n_act), exploration_std * np.ones(n_act))
    return adapt_target(CarolTD3, env, sources, weights, total_timesteps, action_noise=action_noise, **options)
