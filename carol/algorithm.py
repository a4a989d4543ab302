"""The CARoL source contract, one home for the three targets (CarolPPO, CarolDQN, CarolTD3).

:class:`CarolState` (what CARoL adds to an SB3 model) and :func:`make_state` (validate and freeze the sources);
:class:`CarolAlgorithm`, the base each target lists before its SB3 class; :func:`adapt_target`, the
build-then-adapt path of the three; :class:`LossLog`, the loss values one ``train()`` reports.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Self, TypeVar

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import VecEnv
from tqdm.auto import tqdm

from carol.knowledge import Source, SourceWeights, check_sources, validate_weights
from carol.metrics import EpisodeMetricsCallback, MetricsCallback

__all__ = ["CarolAlgorithm", "CarolState", "LossLog", "adapt_target", "make_state"]


@dataclass
class CarolState:
    """What CARoL adds to an SB3 algorithm; kept out of the saved zip so it stays a plain SB3 model."""

    sources: list[Source]
    weights: th.Tensor
    knowledge_coef: float
    rl_coef: float
    train_metrics: dict[str, float] = field(default_factory=dict)

    @property
    def active(self) -> list[tuple[Source, th.Tensor]]:
        """(source, weight) pairs that contribute (weight > 0 and a non-zero knowledge coefficient)."""
        if self.knowledge_coef == 0:
            return []
        return [(s, w) for s, w in zip(self.sources, self.weights, strict=True) if w > 0]

    def contributing(self) -> tuple[list[Source], th.Tensor]:
        """The contributing sources and their weights; ValueError when there are none."""
        pairs = self.active
        if not pairs:
            raise ValueError("no source contributes (no sources, all weights zero, or knowledge_coef=0)")
        return [s for s, _ in pairs], th.stack([w for _, w in pairs])


def make_state(
    sources: Sequence[Source],
    weights: SourceWeights | None,
    knowledge_coef: float,
    rl_coef: float,
    observation_space: gym.Space,
    action_space: gym.Space,
) -> CarolState:
    """Validate sources against the target's spaces and the weights; freeze the source networks."""
    sources = list(sources)
    check_sources(sources, observation_space, action_space)
    if weights is None:
        if sources:
            raise ValueError("weights are required when sources are given")
        weights = []
    w = validate_weights(weights, len(sources))
    if knowledge_coef < 0 or rl_coef < 0:
        raise ValueError(f"knowledge_coef and rl_coef must be >= 0, got {knowledge_coef}, {rl_coef}")
    if rl_coef == 0 and (knowledge_coef == 0 or not sources):
        raise ValueError("nothing to learn: set rl_coef > 0 or give sources with knowledge_coef > 0")
    for src in sources:
        src.model.policy.set_training_mode(False)
        src.model.policy.requires_grad_(False)
    return CarolState(sources, w, float(knowledge_coef), float(rl_coef))


@dataclass
class LossLog:
    """The knowledge and RL loss values of one ``train()`` call, for the logs and per-iteration metrics."""

    knowledge: list[float] = field(default_factory=list)
    rl: list[float] = field(default_factory=list)
    terms: defaultdict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    """The parts of the knowledge loss a target reports on its own (its ``loss_terms``), by name."""


class CarolAlgorithm(BaseAlgorithm):
    """An SB3 algorithm adapted to a target task with knowledge from frozen sources (CARoL).

    A target class lists it before its SB3 class (``class CarolDQN(CarolAlgorithm, DQN)``), states
    ``source_policy`` (the SB3 policy type its sources need), ``source_requirement`` (the end of the TypeError
    for another type), ``adapt_description`` (the progress bar's label), ``default_net_arch`` and
    ``default_learning_rate`` (its target's, in :func:`adapt_target`) and ``carol_settings`` (its own CARoL
    attributes). This base validates and freezes the sources (:func:`make_state`),
    keeps them in ``self.carol`` and keeps all of it out of the saved zip, which therefore loads with the plain
    SB3 class.
    """

    #: The SB3 policy type(s) every source's ``model.policy`` must have.
    source_policy: ClassVar[type[BasePolicy] | tuple[type[BasePolicy], ...]]
    #: Ends the TypeError for a source of another type, e.g. ``"value-based CARoL needs DQN"``.
    source_requirement: ClassVar[str]
    #: The progress bar's label.
    adapt_description: ClassVar[str]
    #: The target's hidden layers and learning rate where :func:`adapt_target` is given none (the paper's).
    default_net_arch: ClassVar[tuple[int, ...]]
    default_learning_rate: ClassVar[float]
    #: The subclass's own CARoL settings (attribute names), not saved either.
    carol_settings: ClassVar[tuple[str, ...]] = ()
    #: The parts of its knowledge loss it logs (``train/<name>``) and hands to the callback (NaN when off).
    loss_terms: ClassVar[tuple[str, ...]] = ()

    carol: CarolState

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: gym.Env | VecEnv | str | None,
        *,
        sources: Sequence[Source] = (),
        weights: SourceWeights | None = None,
        knowledge_coef: float = 1.0,
        rl_coef: float = 0.0,
        **sb3_kwargs: Any,
    ) -> None:
        super().__init__(policy, env, **sb3_kwargs)  # the SB3 algorithm that follows in the MRO
        # CARoL: validate and freeze the sources, keep the adaptation settings.
        if not sb3_kwargs.get("_init_setup_model", True):  # SB3 load() builds the shell: continue as plain RL
            self.carol = CarolState([], validate_weights([], 0), 0.0, 1.0)
        else:
            self.carol = make_state(
                sources, weights, knowledge_coef, rl_coef, self.observation_space, self.action_space
            )
        self.carol.train_metrics = dict.fromkeys(("knowledge_loss", "rl_loss", *self.loss_terms), math.nan)
        for src in self.carol.sources:
            if not isinstance(src.model.policy, self.source_policy):
                raise TypeError(f"source {src.name!r} is {type(src.model).__name__}; {self.source_requirement}")

    @classmethod
    def mlp(
        cls,
        env: gym.Env | VecEnv,
        sources: Sequence[Source],
        weights: SourceWeights | None,
        net_arch: Sequence[int],
        **kwargs: Any,
    ) -> Self:
        """A target with SB3's ``MlpPolicy`` of hidden layers ``net_arch`` (a ``policy_kwargs`` adds to it)."""
        policy_kwargs = {"net_arch": list(net_arch), **kwargs.pop("policy_kwargs", {})}
        return cls("MlpPolicy", env, sources=sources, weights=weights, policy_kwargs=policy_kwargs, **kwargs)

    def adapt(
        self,
        total_timesteps: int,
        *,
        callback: MetricsCallback | None = None,
        progress_bar: bool = False,
        desc: str | None = None,
    ) -> Self:
        """Run the algorithm for ``total_timesteps`` env steps, an iteration being one finished episode.

        ``callback`` gets one metrics dict per iteration; ``desc`` labels the progress bar (default
        ``adapt_description``).
        """
        with tqdm(total=total_timesteps, desc=desc or self.adapt_description, disable=not progress_bar) as bar:
            return self.learn(total_timesteps, callback=EpisodeMetricsCallback(self.carol, callback, bar))

    def _excluded_save_params(self) -> list[str]:
        # CARoL: the sources and CARoL settings are not part of the saved (plain SB3) model.
        return [*super()._excluded_save_params(), "carol", *self.carol_settings]

    def _carol_rl_loss(self, rl_loss: th.Tensor, log: LossLog) -> th.Tensor:
        """``rl_coef * rl_loss`` (0 for pure CARoL); the value goes to ``log.rl`` while ``rl_coef > 0``."""
        if self.carol.rl_coef > 0:
            log.rl.append(rl_loss.item())
        return self.carol.rl_coef * rl_loss

    def _carol_add_knowledge(self, loss: th.Tensor, knowledge_loss: th.Tensor, log: LossLog) -> th.Tensor:
        """``loss + knowledge_coef * knowledge_loss``; the knowledge term's value goes to ``log.knowledge``."""
        log.knowledge.append(knowledge_loss.item())
        return loss + self.carol.knowledge_coef * knowledge_loss

    def _record_carol_losses(self, log: LossLog) -> None:
        """Keep the mean knowledge and RL loss and each of ``loss_terms`` of this update for the metrics; log
        ``train/knowledge_loss`` and ``train/<term>`` where they were computed."""
        values = {"knowledge_loss": log.knowledge, "rl_loss": log.rl, **{t: log.terms[t] for t in self.loss_terms}}
        self.carol.train_metrics = {k: float(np.mean(v)) if v else math.nan for k, v in values.items()}
        for name in ("knowledge_loss", *self.loss_terms):
            if values[name]:
                self.logger.record(f"train/{name}", self.carol.train_metrics[name])


TargetT = TypeVar("TargetT", bound=CarolAlgorithm)


def adapt_target(
    algorithm: type[TargetT],
    env: gym.Env | VecEnv,
    sources: Sequence[Source],
    weights: SourceWeights | None,
    budget: int,
    *,
    net_arch: Sequence[int] | None = None,
    learning_rate: float | None = None,
    rl_coef: float = 0.0,
    knowledge_coef: float = 1.0,
    seed: int = 0,
    callback: MetricsCallback | None = None,
    progress_bar: bool = False,
    desc: str | None = None,
    adapt_options: Mapping[str, Any] | None = None,
    **settings: Any,
) -> TargetT:
    """Build ``algorithm``'s target on the weighted sources and run its :meth:`~CarolAlgorithm.adapt` for ``budget``.

    The target is SB3's ``MlpPolicy`` with hidden layers ``net_arch`` trained at ``learning_rate`` (None: the
    algorithm's ``default_net_arch``, ``default_learning_rate``); ``algorithm`` brings the loss (its ``train``).
    ``settings`` go to its constructor (its CARoL settings and SB3's arguments), ``adapt_options`` to its
    ``adapt``. ``rl_coef``, ``knowledge_coef`` as in :class:`CarolAlgorithm`; ``seed`` seeds SB3.
    """
    model = algorithm.mlp(
        env,
        sources,
        weights,
        algorithm.default_net_arch if net_arch is None else net_arch,
        learning_rate=algorithm.default_learning_rate if learning_rate is None else learning_rate,
        knowledge_coef=knowledge_coef,
        rl_coef=rl_coef,
        seed=seed,
        **settings,
    )
    return model.adapt(budget, callback=callback, progress_bar=progress_bar, desc=desc, **(adapt_options or {}))
