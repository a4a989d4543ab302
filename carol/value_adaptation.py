"""Algorithm 2 (value-based CARoL) and CARoL+ on top of SB3 DQN."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import DQN
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.dqn.policies import DQNPolicy
from torch.nn import functional as F

from carol.algorithm import CarolAlgorithm, LossLog, adapt_target
from carol.knowledge import Source, SourceWeights
from carol.losses import weighted_bootstrap_target

__all__ = ["CarolDQN", "adapt_value"]


def _source_policy(source: Source) -> DQNPolicy:
    """The source's policy (its type is checked by :class:`~carol.algorithm.CarolAlgorithm`)."""
    assert isinstance(source.model.policy, DQNPolicy)
    return source.model.policy


class CarolDQN(CarolAlgorithm, DQN):
    """DQN whose update minimises ``rl_coef * L_TD + knowledge_coef * L_Q`` (eqs. 7-8).

    L_Q regresses Q_g(s, a) (squared error, as eq. 8) toward ``r + gamma sum_i w_i max_a' Q_i(s', a')`` from
    frozen source DQNs instead of Q_g's own target network. ``rl_coef=0`` is CARoL (Algorithm 2),
    ``rl_coef>0`` adds SB3's usual Huber TD loss (CARoL+), no sources with ``rl_coef=1`` is plain DQN.
    ``sources``, ``weights``, ``knowledge_coef`` and ``rl_coef`` as in :class:`~carol.algorithm.CarolAlgorithm`;
    the rest goes to DQN. Saved zips are plain DQN zips.
    """

    source_policy = DQNPolicy
    source_requirement = "value-based CARoL needs DQN"
    adapt_description = "CARoL value adaptation"
    default_net_arch, default_learning_rate = (32, 32), 1e-3

    def knowledge_target(
        self, rewards: th.Tensor, dones: th.Tensor, next_obs: th.Tensor, discounts: float | th.Tensor
    ) -> th.Tensor:
        """The eq. 7-8 target for a batch, shape (N, 1) (no gradient)."""
        sources, weights = self.carol.contributing()
        with th.no_grad():
            next_q = [_source_policy(src).q_net(next_obs) for src in sources]
            return weighted_bootstrap_target(rewards, dones, next_q, weights.to(next_obs.device), discounts)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        """DQN.train with the CARoL target added (changes marked ``# CARoL:``)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)

        losses = []
        carol_log = LossLog()  # CARoL: extra logs
        assert self.replay_buffer is not None
        for _ in range(gradient_steps):
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma

            with th.no_grad():
                next_q_values = self.q_net_target(replay_data.next_observations)
                next_q_values, _ = next_q_values.max(dim=1)
                next_q_values = next_q_values.reshape(-1, 1)
                target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values

            current_q_values = self.q_net(replay_data.observations)
            current_q_values = th.gather(current_q_values, dim=1, index=replay_data.actions.long())

            loss = F.smooth_l1_loss(current_q_values, target_q_values)
            # CARoL: weight the TD loss by rl_coef (0 for pure CARoL) and add L_Q toward the eq. 7 target.
            loss = self._carol_rl_loss(loss, carol_log)
            if self.carol.active:
                carol_target = self.knowledge_target(
                    replay_data.rewards, replay_data.dones, replay_data.next_observations, discounts
                )
                loss = self._carol_add_knowledge(loss, F.mse_loss(current_q_values, carol_target), carol_log)
            losses.append(loss.item())

            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()

        self._n_updates += gradient_steps

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", np.mean(losses))
        # CARoL: knowledge/RL loss for logs and per-episode metrics.
        self._record_carol_losses(carol_log)


def adapt_value(
    env: gym.Env | VecEnv,
    sources: Sequence[Source],
    weights: SourceWeights | None,
    *,
    total_timesteps: int,
    **options: Any,
) -> CarolDQN:
    """:func:`~carol.algorithm.adapt_target` with :class:`CarolDQN`: Algorithm 2 for ``total_timesteps`` env steps.

    Defaults: a {32, 32} target, lr 1e-3. ``options``: ``net_arch``, ``learning_rate``, ``rl_coef`` (> 0 gives
    CARoL+), ``knowledge_coef``, ``seed``, ``callback``, ``progress_bar``, ``desc`` as in ``adapt_target``, and
    DQN's own arguments.
    """
    return adapt_target(CarolDQN, env, sources, weights, total_timesteps, **options)
