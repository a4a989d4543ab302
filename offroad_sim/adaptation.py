"""The held-out adaptation pipeline behind `python -m offroad_sim.adapt` (one seed).

Steps, as in the paper's real-world experiment: (1) collect target trajectories with an explorer
(the scripted driver with noise stands in for manual driving); (2) contextual similarity weights from
the sources' transition models; (3) adapt a {32, 32} target policy with CARoL (Algorithm 1) and the
baselines on the same budget; (4) evaluate every method and each source (SK) on the same held-out
episodes.

Reset seeds keep the phases apart: context trials use CONTEXT_SEEDS, adaptation ADAPT_SEEDS, evaluation
EVAL_SEEDS (offset by 1000 x the pipeline seed); each maps to a held-out geometry through the preset.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm import tqdm

from carol import Source, adapt_policy, prediction_errors, similarity_weights, uniform_weights
from offroad_sim.context_data import collect_episodes, noisy
from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import EpisodeResult, deterministic_policy, run_episode, summarise

CONTEXT_SEEDS, ADAPT_SEEDS, EVAL_SEEDS = 300_000, 400_000, 500_000


@dataclasses.dataclass(frozen=True)
class AdaptConfig:
    """Everything one adaptation run depends on (the run folder's config.json)."""

    target: str = "rock"
    """Target terrain preset."""
    friction: float | None = None
    """Override of the target's friction (None: the preset's per-episode draw)."""
    explorer: str = "scripted"
    """How context trials are driven: scripted (pure pursuit + noise), random, policy (first source + noise)."""
    explorer_noise: float = 0.3
    """Std of the explorer's action noise."""
    context_trials: int = 20
    """Episodes of target data for the similarity weights (the paper: 20 manual trials)."""
    reduction: str = "mean"
    """Eq. 3 over samples: 'mean' (default, independent of the sample count) or 'sum' (as written)."""
    space: str = "normalized"
    """Error space of eq. 3: 'normalized' (per-dim variance of the observed change) or 'raw'."""
    temperature: float = 0.1
    """Softmax temperature of eq. 4 on the errors."""
    iterations: int = 10
    """Adaptation iterations (the paper: 10)."""
    episodes_per_iteration: int = 8
    """On-policy episodes per iteration (the paper: 8)."""
    net_arch: tuple[int, ...] = (32, 32)
    """Target policy hidden layers (the paper: {32, 32})."""
    learning_rate: float = 1e-3
    """Adam learning rate of the target (the paper: 1e-3)."""
    divergence: str = "kl"
    """D of eq. 5: 'kl' (exact Gaussian KL) or 'softmax' (eq. 6)."""
    plus: bool = True
    """Also run CARoL+ (the PPO loss added)."""
    lfs_multiplier: int = 0
    """Also run LfS with this many times the budget (0: off)."""
    eval_episodes: int = 50
    """Evaluation episodes per method."""


class OutcomeLog(gym.Wrapper):
    """Records (success, return) of every finished episode, for learning curves."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.episodes: list[tuple[bool, float]] = []
        self._return = 0.0

    def reset(self, **kwargs):
        self._return = 0.0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._return += reward
        if terminated or truncated:
            self.episodes.append((bool(info["is_success"]), self._return))
        return obs, reward, terminated, truncated, info


def explorer_policy(cfg: AdaptConfig, sources: list[Source], seed: int) -> Callable[[np.ndarray], np.ndarray]:
    """The context-trial policy named by `cfg.explorer`."""
    if cfg.explorer == "scripted":
        return ScriptedDriver(noise_std=cfg.explorer_noise, seed=seed).act
    if cfg.explorer == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: rng.uniform(-1.0, 1.0, 2)
    model = sources[0].model
    return noisy(deterministic_policy(model), cfg.explorer_noise, seed)


def context_weights(
    cfg: AdaptConfig, sources: list[Source], seed: int, progress: bool = True
) -> tuple[np.ndarray, np.ndarray, int]:
    """(errors, weights, number of transitions) from `cfg.context_trials` explorer episodes on the target."""
    env = OffroadNavEnv(terrain=cfg.target, friction=cfg.friction)
    seeds = [CONTEXT_SEEDS + 1000 * seed + i for i in range(cfg.context_trials)]
    data, _ = collect_episodes(env, explorer_policy(cfg, sources, seed), seeds, "context trials", progress)
    errors = prediction_errors([s.transition_model for s in sources], data, reduction=cfg.reduction, space=cfg.space)
    return errors, similarity_weights(errors, cfg.temperature), len(data)


def methods(cfg: AdaptConfig, n_sources: int, weights: np.ndarray) -> dict[str, dict[str, Any]]:
    """Adaptation methods on one code path: name -> (weights, rl_coef, budget multiplier)."""
    table = {"CARoL": {"weights": weights, "rl_coef": 0.0, "budget": 1}}
    if cfg.plus:
        table["CARoL+"] = {"weights": weights, "rl_coef": 1.0, "budget": 1}
    table["PD"] = {"weights": uniform_weights(n_sources), "rl_coef": 0.0, "budget": 1}
    table["LfS"] = {"weights": None, "rl_coef": 1.0, "budget": 1}
    if cfg.lfs_multiplier > 1:
        table[f"LfS x{cfg.lfs_multiplier}"] = {"weights": None, "rl_coef": 1.0, "budget": cfg.lfs_multiplier}
    return table


def adapt_one(
    cfg: AdaptConfig,
    sources: list[Source],
    spec: dict[str, Any],
    seed: int,
    progress: bool = True,
    on_iteration: Callable[[dict[str, float]], None] | None = None,
):
    """Adapt one target policy; returns (model, curve rows: iteration, episodes, env_steps, success, reward).
    `on_iteration` receives each curve row as it is made."""
    logged = OutcomeLog(OffroadNavEnv(terrain=cfg.target, friction=cfg.friction))
    venv = DummyVecEnv([lambda: logged])
    venv.seed(ADAPT_SEEDS + 1000 * seed)
    curve: list[dict[str, float]] = []
    done_before = 0

    def record(metrics: dict[str, float]) -> None:
        nonlocal done_before
        new = logged.episodes[done_before:]
        done_before = len(logged.episodes)
        curve.append(
            {
                "iteration": metrics["iteration"],
                "episodes": len(logged.episodes),
                "env_steps": metrics["env_steps"],
                "success": float(np.mean([s for s, _ in new])) if new else np.nan,
                "reward": float(np.mean([r for _, r in new])) if new else np.nan,
            }
        )
        if on_iteration is not None:
            on_iteration(curve[-1])

    model = adapt_policy(
        venv,
        sources if spec["weights"] is not None else [],
        spec["weights"] if spec["weights"] is not None else [],
        iterations=cfg.iterations * spec["budget"],
        episodes_per_iteration=cfg.episodes_per_iteration,
        rl_coef=spec["rl_coef"],
        knowledge_coef=1.0 if spec["weights"] is not None else 0.0,
        divergence=cfg.divergence,
        net_arch=cfg.net_arch,
        learning_rate=cfg.learning_rate,
        seed=seed,
        callback=record,
        progress_bar=progress,
    )
    return model, curve


def evaluate(
    cfg: AdaptConfig,
    act: Callable[[np.ndarray], np.ndarray],
    seed: int,
    desc: str,
    progress: bool = True,
    recorder=None,
) -> list[EpisodeResult]:
    """`cfg.eval_episodes` held-out episodes, the same for every method (reset seeds EVAL_SEEDS + ...).
    With an offroad_sim.viz.EpisodeRecorder, the first episode is recorded under `desc`."""
    env = OffroadNavEnv(terrain=cfg.target, friction=cfg.friction)
    seeds = [EVAL_SEEDS + 1000 * seed + i for i in range(cfg.eval_episodes)]
    results = []
    for i, s in enumerate(tqdm(seeds, desc=f"eval {desc}", leave=False, disable=not progress)):
        if recorder is not None and i == 0:
            from offroad_sim.viz import record_episode

            results.append(record_episode(env, act, s, recorder, label=f"{desc}-seed{s}"))
        else:
            results.append(run_episode(env, act, s))
    return results


def run_pipeline(
    cfg: AdaptConfig, sources: list[Source], seed: int, progress: bool = True, recorder=None
) -> dict[str, Any]:
    """The whole pipeline for one seed: weights, adapted models, curves, evaluation results, timings.
    An offroad_sim.viz.EpisodeRecorder, if given, receives the weights, the CARoL curve and one
    evaluation episode per method."""
    timings: dict[str, float] = {}
    started = time.perf_counter()
    errors, weights, n_context = context_weights(cfg, sources, seed, progress)
    timings["context_s"] = time.perf_counter() - started
    if recorder is not None:
        recorder.log_weights([s.name for s in sources], weights)

    models, curves, results = {}, {}, {}
    for source in sources:
        results[f"SK {source.name}"] = evaluate(
            cfg, deterministic_policy(source.model), seed, f"SK {source.name}", progress, recorder
        )
    for name, spec in methods(cfg, len(sources), weights).items():
        t0 = time.perf_counter()
        log = None
        if recorder is not None:

            def log(row, name=name):
                recorder.log_iteration(
                    int(row["iteration"]), {f"{name} {k}": v for k, v in row.items() if k in ("success", "reward")}
                )

        models[name], curves[name] = adapt_one(cfg, sources, spec, seed, progress, log)
        timings[f"adapt_{name}_s"] = time.perf_counter() - t0
        results[name] = evaluate(cfg, deterministic_policy(models[name]), seed, name, progress, recorder)
    timings["total_s"] = time.perf_counter() - started
    return {
        "seed": seed,
        "errors": errors.tolist(),
        "weights": weights.tolist(),
        "context_transitions": n_context,
        "models": models,
        "curves": curves,
        "results": results,
        "summary": {name: summarise(r) for name, r in results.items()},
        "timings": timings,
    }
