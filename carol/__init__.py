"""CARoL: Context-aware Adaptation for Robot Learning (env-agnostic library).

Context: :func:`fit_transition_model` per source; similarity: :func:`prediction_errors` +
:func:`similarity_weights` (or :func:`context_weights`); adaptation: :func:`adapt_policy` (Algorithm 1, PPO),
:func:`adapt_value` (Algorithm 2, DQN), :func:`adapt_actor_critic` (Algorithm 3, TD3), each a thin front of
:func:`adapt_target` (build the target on the weighted sources, then adapt); ``rl_coef > 0`` gives CARoL+.
Baselines: :func:`evaluate_source` (SK, per-episode returns by reset seed), :func:`policy_distillation` (PD),
:func:`learn_from_scratch` (LfS), :func:`reptile` + :func:`fine_tune` (MAML, first order). All three targets
share :class:`CarolAlgorithm` (the source contract). Online context: :class:`OnlineWeights` (weights that follow
the stream of target transitions), :class:`MixturePolicy`, :class:`OnlineWeightsWrapper` (docs/carol_online.md).
Quality-aware weights: :func:`quality_weights` (eq. 4 tilted by each source's performance on the target),
:func:`choose_eta`; a blend that keeps a strategy whole: :class:`EpisodeBlend` (docs/results/online.md).
Recorded context: :func:`load_context_data` (Minari or .npz), :func:`read_weights`. See docs/carol.md.
"""

from carol.actor_critic_adaptation import CarolTD3, adapt_actor_critic
from carol.algorithm import CarolAlgorithm, adapt_target
from carol.baselines import Evaluation, evaluate_source, learn_from_scratch, policy_distillation, uniform_weights
from carol.blends import EpisodeBlend, EpisodeBlendWrapper, gaussian_blend
from carol.data import Transitions, collect_transitions
from carol.data_report import DataReport, WeightsReport, data_report, read_weights, read_weights_report
from carol.datasets import ContextData, DatasetError, check_context_data, load_context_data
from carol.knowledge import (
    Source,
    SourceLoadError,
    SpaceMismatchError,
    check_sources,
    check_transition_model,
    deterministic_action,
    load_source,
    save_source,
)
from carol.losses import (
    action_divergence,
    policy_divergence,
    weighted_action_loss,
    weighted_bootstrap_target,
    weighted_critic_loss,
    weighted_policy_loss,
)
from carol.meta_learning import MetaTraining, fine_tune, reptile
from carol.online import MixturePolicy, OnlineWeights, OnlineWeightsWrapper, change_variance, source_change_variance
from carol.policy_adaptation import CarolPPO, adapt_policy
from carol.quality import QualityEvidence, choose_eta, quality_weights, source_advantages
from carol.similarity import (
    DEFAULT_TEMPERATURE,
    REDUCTIONS,
    context_weights,
    prediction_errors,
    similarity_weights,
    weight_interval,
)
from carol.statistics import MIN_SEEDS_FOR_VERDICT, Interval, bootstrap_mean, paired_difference, t_interval, verdict
from carol.transition import (
    PAPER_TRANSITION_HIDDEN,
    TransitionFitReport,
    TransitionModel,
    TransitionModelLoadError,
    fit_transition_model,
    load_transition_model,
)
from carol.value_adaptation import CarolDQN, adapt_value

__all__ = [
    "DEFAULT_TEMPERATURE",
    "REDUCTIONS",
    "Interval",
    "MIN_SEEDS_FOR_VERDICT",
    "MetaTraining",
    "MixturePolicy",
    "OnlineWeights",
    "OnlineWeightsWrapper",
    "change_variance",
    "source_change_variance",
    "EpisodeBlend",
    "EpisodeBlendWrapper",
    "gaussian_blend",
    "QualityEvidence",
    "choose_eta",
    "quality_weights",
    "source_advantages",
    "bootstrap_mean",
    "paired_difference",
    "t_interval",
    "verdict",
    "PAPER_TRANSITION_HIDDEN",
    "CarolAlgorithm",
    "CarolDQN",
    "CarolPPO",
    "CarolTD3",
    "ContextData",
    "Evaluation",
    "DataReport",
    "DatasetError",
    "WeightsReport",
    "check_context_data",
    "data_report",
    "load_context_data",
    "read_weights",
    "read_weights_report",
    "Source",
    "SourceLoadError",
    "SpaceMismatchError",
    "TransitionFitReport",
    "TransitionModel",
    "TransitionModelLoadError",
    "Transitions",
    "action_divergence",
    "adapt_actor_critic",
    "adapt_policy",
    "adapt_target",
    "adapt_value",
    "check_sources",
    "check_transition_model",
    "collect_transitions",
    "context_weights",
    "deterministic_action",
    "evaluate_source",
    "fine_tune",
    "fit_transition_model",
    "learn_from_scratch",
    "load_source",
    "load_transition_model",
    "policy_distillation",
    "policy_divergence",
    "prediction_errors",
    "reptile",
    "save_source",
    "similarity_weights",
    "uniform_weights",
    "weighted_action_loss",
    "weighted_bootstrap_target",
    "weighted_critic_loss",
    "weighted_policy_loss",
    "weight_interval",
]
