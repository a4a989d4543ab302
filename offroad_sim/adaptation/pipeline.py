"""The held-out adaptation pipeline behind `python -m offroad_sim.adapt` (one pipeline seed).

Steps, as in the paper's real-world experiment: (1) collect target trajectories with an explorer
(the scripted driver with noise stands in for manual driving); (2) contextual similarity weights from
the sources' transition models (offroad_sim.adaptation.context); (3) adapt a {32, 32} target policy with
CARoL (Algorithm 1) and the baselines on the same budget (offroad_sim.adaptation.methods); (4) evaluate
every method and each source (SK) on the same held-out episodes.

With AdaptConfig.quality_eta > 0, step 2 also drives each source on the target (its quality trials) and tilts
the weights by its success (carol.quality_weights).

Reset seeds keep the phases apart (offroad_sim.seeds): TARGET_CONTEXT, QUALITY_TRIALS, ADAPTATION and
HELD_OUT_EVAL, each offset by PIPELINE_STRIDE x the pipeline seed; each maps to a held-out geometry through the
preset.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from tqdm import tqdm

from carol import Source, adapt_policy, deterministic_action
from offroad_sim import seeds
from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.adaptation.context import ContextWeights, explorer_policy, given_context, measure_context
from offroad_sim.adaptation.methods import Method, methods
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import EpisodeResult, run_episode, summarise
from runkit.atomic import atomic_write
from runkit.runs import write_json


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


def adapt_one(
    cfg: AdaptConfig,
    sources: list[Source],
    method: Method,
    seed: int,
    progress: bool = True,
    on_iteration: Callable[[dict[str, float]], None] | None = None,
):
    """Adapt one target policy; returns (model, curve rows: iteration, episodes, env_steps, success, reward).
    `on_iteration` receives each curve row as it is made. The budget is cfg.iterations x
    cfg.episodes_per_iteration x method.budget episodes, driven in iterations of that many episodes, or, with a
    method.recipe, in PPO rollouts of its n_steps until the episodes are driven."""
    env = OffroadNavEnv(terrain=cfg.target, friction=cfg.friction)
    logged = OutcomeLog(env)
    venv = DummyVecEnv([lambda: logged])
    venv.seed(seeds.phase_seeds(seeds.ADAPTATION, seed, 1)[0])
    curve: list[dict[str, float]] = []
    budget_episodes = cfg.iterations * cfg.episodes_per_iteration * method.budget
    done_before = 0

    def record(metrics: dict[str, float]) -> bool:
        nonlocal done_before
        new = logged.episodes[done_before:]
        done_before = len(logged.episodes)
        curve.append({"iteration": metrics["iteration"], "episodes": len(logged.episodes),
                      "env_steps": metrics["env_steps"],
                      "success": float(np.mean([s for s, _ in new])) if new else np.nan,
                      "reward": float(np.mean([r for _, r in new])) if new else np.nan})  # fmt: skip
        if on_iteration is not None:
            on_iteration(curve[-1])
        return len(logged.episodes) < budget_episodes

    model = adapt_policy(
        venv,
        sources if method.uses_sources else [],
        method.weights if method.uses_sources else [],
        rl_coef=method.rl_coef,
        knowledge_coef=1.0 if method.uses_sources else 0.0,
        divergence=cfg.divergence,
        net_arch=cfg.net_arch,
        seed=seed,
        callback=record,
        progress_bar=progress,
        desc=f"adapt {method.name}",
        **schedule(cfg, method, budget_episodes, env.config.max_episode_steps),
    )
    return model, curve


def schedule(cfg: AdaptConfig, method: Method, episodes: int, max_episode_steps: int) -> dict[str, Any]:
    """adapt_policy's iterations, episodes per iteration, learning rate and PPO settings for `method`: Algorithm 1's
    iterations of cfg.episodes_per_iteration episodes at cfg.learning_rate, or, with a method.recipe, its
    settings and enough rollouts of its n_steps for `episodes` episodes of at most `max_episode_steps` (the
    adaptation stops once they are driven)."""
    recipe = method.recipe
    if recipe is None:
        return {"iterations": cfg.iterations * method.budget, "episodes_per_iteration": cfg.episodes_per_iteration,
                "learning_rate": cfg.learning_rate}  # fmt: skip
    return {"iterations": -(-episodes * max_episode_steps // recipe.n_steps), "episodes_per_iteration": None,
            "policy_kwargs": {"log_std_init": recipe.log_std_init}, **recipe.sb3_kwargs()}  # fmt: skip


def evaluate(
    cfg: AdaptConfig,
    act: Callable[[np.ndarray], np.ndarray],
    seed: int,
    desc: str,
    progress: bool = True,
    recorder=None,
) -> list[EpisodeResult]:
    """`cfg.eval_episodes` held-out episodes, the same for every method (reset seeds seeds.HELD_OUT_EVAL).
    With an offroad_sim.viz.EpisodeRecorder, the first episode is recorded under `desc`."""
    env = OffroadNavEnv(terrain=cfg.target, friction=cfg.friction)
    reset_seeds = seeds.phase_seeds(seeds.HELD_OUT_EVAL, seed, cfg.eval_episodes)
    results = []
    for i, s in enumerate(tqdm(reset_seeds, desc=f"eval {desc}", leave=False, disable=not progress)):
        if recorder is not None and i == 0:
            from offroad_sim.viz import record_episode

            results.append(record_episode(env, act, s, recorder, label=f"{desc}-seed{s}"))
        else:
            results.append(run_episode(env, act, s))
    return results


@dataclass(frozen=True)
class SeedResult:
    """Everything one pipeline seed produced (the adapted models are files under the run's models/)."""

    seed: int
    context: ContextWeights
    weights: np.ndarray
    """CARoL's and CARoL+'s weights: the context's, or the quality-aware ones (AdaptConfig.quality_eta > 0)."""
    curves: dict[str, list[dict[str, float]]]
    """Method -> one row per iteration: iteration, episodes, env_steps, success, reward (on-policy)."""
    results: dict[str, list[EpisodeResult]]
    """Method or 'SK <source>' -> its held-out evaluation episodes (the same reset seeds for all)."""
    timings: dict[str, float]
    """Seconds per step (context_s, adapt_<method>_s, total_s), as first computed."""

    @property
    def summary(self) -> dict[str, dict[str, Any]]:
        """Method -> offroad_sim.episodes.summarise of its evaluation."""
        return {name: summarise(episodes) for name, episodes in self.results.items()}


class MissingPart(LookupError):
    """A read-only PartStore was asked for a unit that has not been computed."""


class PartStore:
    """One JSON file per finished unit of work (a pipeline seed's context weights, one SK evaluation, one
    adapted method), written atomically when the unit ends: a killed run loses only the unit in progress,
    and a resumed run recomputes exactly that (every unit is seeded by itself alone). A `read_only` store
    never computes: it raises MissingPart for a unit without a file (reading finished results)."""

    def __init__(self, folder: Path | None, read_only: bool = False) -> None:
        self.folder = folder  # None: keep nothing (a single uninterrupted pass)
        self.read_only = read_only

    def path(self, seed: int, unit: str) -> Path | None:
        return None if self.folder is None else self.folder / f"seed{seed}" / f"{file_stem(unit)}.json"

    def get_or_make(self, seed: int, unit: str, make: Callable[[], dict[str, Any]]) -> tuple[dict[str, Any], bool]:
        """(the stored part, True) if it exists, else (make(), False) after storing it."""
        path = self.path(seed, unit)
        if path is not None and path.is_file():
            return json.loads(path.read_text()), True
        if self.read_only:
            raise MissingPart(f"{path}: not computed yet")
        part = make()
        if path is not None:
            write_json(path, part)
        return part, False


def file_stem(name: str) -> str:
    """A method or source name as a file name: 'CARoL+' -> 'CARoLplus', 'SK grass' -> 'SK_grass'."""
    return name.replace(" ", "_").replace("+", "plus")


def model_path(models: Path, name: str, seed: int) -> Path:
    """Where the adapted model of method `name` at pipeline `seed` is saved."""
    return models / f"{file_stem(name)}-seed{seed}.zip"


def timed(make: Callable[[], dict[str, Any]]) -> Callable[[], dict[str, Any]]:
    """`make` with its wall time, seconds, added to the part it returns as time_s."""

    def run() -> dict[str, Any]:
        started = time.perf_counter()
        part = make()
        part["time_s"] = time.perf_counter() - started
        return part

    return run


def context_part(cfg: AdaptConfig, sources: list[Source], seed: int, parts: PartStore, progress: bool = True,
                 recorder=None) -> tuple[ContextWeights, float]:  # fmt: skip
    """(the weights of step 1-2, seconds they took when computed): cfg.weights_file's, or measured on the target
    with cfg's explorer and budget; stored in `parts` as the unit 'context'."""

    def context() -> dict[str, Any]:
        if cfg.weights_file is not None:
            return given_context(cfg.weights_file, sources).to_dict()
        act = explorer_policy(cfg, sources, seed)
        found = measure_context(
            sources, cfg.target, cfg.friction, act, cfg.context_trials, seed, max_trials=cfg.context_max_trials,
            width=cfg.context_width, reduction=cfg.reduction, space=cfg.space, temperature=cfg.temperature,
            progress=progress,
        )  # fmt: skip
        return found.to_dict()

    ctx, stored = parts.get_or_make(seed, "context", timed(context))
    weights = ContextWeights.from_dict(ctx)
    if recorder is not None and not stored:
        recorder.log_weights([s.name for s in sources], weights.weights)
    return weights, ctx["time_s"]


def source_successes(sources: list[Source], env: OffroadNavEnv, start: int, seed: int, count: int) -> list[list[float]]:
    """Per source, the 0/1 successes of the source itself driven on `env` (deterministic) at the reset seeds
    `seeds.phase_seeds(start, seed, count)`."""
    return [[float(run_episode(env, deterministic_action(s.model), r).success)
             for r in seeds.phase_seeds(start, seed, count)] for s in sources]  # fmt: skip


def quality_part(
    cfg: AdaptConfig, sources: list[Source], seed: int, parts: PartStore
) -> tuple[list[list[float]], float]:
    """(per source the successes of its cfg.quality_episodes quality trials on cfg's target, seconds they took
    when computed), stored in `parts` as the unit 'quality'."""

    def make() -> dict[str, Any]:
        env = OffroadNavEnv(terrain=cfg.target, friction=cfg.friction)
        return {"successes": source_successes(sources, env, seeds.QUALITY_TRIALS, seed, cfg.quality_episodes)}

    part = parts.get_or_make(seed, "quality", timed(make))[0]
    return part["successes"], part.get("time_s", 0.0)


def carol_weights(cfg: AdaptConfig, sources: list[Source], context: ContextWeights, seed: int,
                  parts: PartStore) -> tuple[np.ndarray, float]:  # fmt: skip
    """(CARoL's weights, seconds of the quality trials when computed): the context's weights and 0, or with
    cfg.quality_eta > 0 eq. 4 tilted by each source's success in its quality trials (carol.quality_weights)."""
    if cfg.quality_eta == 0:
        return context.weights, 0.0
    from carol.quality import quality_weights, source_advantages

    successes, seconds = quality_part(cfg, sources, seed, parts)
    return quality_weights(context.errors, source_advantages(successes), cfg.temperature, cfg.quality_eta), seconds


def policy_part(cfg: AdaptConfig, name: str, model, seed: int, parts: PartStore, progress: bool = True,
                recorder=None) -> list[EpisodeResult]:  # fmt: skip
    """The held-out evaluation of a fixed policy (a source's: SK; the trained-on-target ceiling), stored in
    `parts` as the unit `name`."""

    def make() -> dict[str, Any]:
        episodes = evaluate(cfg, deterministic_action(model), seed, name, progress, recorder)
        return {"results": [r.to_dict() for r in episodes]}

    part, _ = parts.get_or_make(seed, name, timed(make))
    return [EpisodeResult(**r) for r in part["results"]]


def method_part(cfg: AdaptConfig, sources: list[Source], method: Method, seed: int, parts: PartStore,
                models: Path, progress: bool = True, recorder=None) -> dict[str, Any]:  # fmt: skip
    """The part of one adapted method (its curve, held-out results and time_s; the model saved under `models`),
    from `parts` or computed and stored there."""

    def adapt() -> dict[str, Any]:
        log = None
        if recorder is not None:

            def log(row):
                metrics = {f"{method.name} {k}": v for k, v in row.items() if k in ("success", "reward")}
                recorder.log_iteration(int(row["iteration"]), metrics)

        model, curve = adapt_one(cfg, sources, method, seed, progress, log)
        atomic_write(model_path(models, method.name, seed), model.save)
        episodes = evaluate(cfg, deterministic_action(model), seed, method.name, progress, recorder)
        return {"curve": curve, "results": [r.to_dict() for r in episodes]}

    return parts.get_or_make(seed, method.name, timed(adapt))[0]


def run_pipeline(cfg: AdaptConfig, sources: list[Source], seed: int, parts: PartStore, models: Path,
                 progress: bool = True, recorder=None) -> SeedResult:  # fmt: skip
    """The whole pipeline for one seed: weights, adapted models (saved under `models`), curves, evaluation
    results, timings. Finished units come from `parts` (see PartStore), the others are computed and stored.
    An offroad_sim.viz.EpisodeRecorder, if given, receives the weights, the curves and one evaluation
    episode per method, of the units computed in this call."""
    context_weights, context_s = context_part(cfg, sources, seed, parts, progress, recorder)
    timings = {"context_s": context_s}
    curves, results = {}, {}
    for source in sources:
        name = f"SK {source.name}"
        results[name] = policy_part(cfg, name, source.model, seed, parts, progress, recorder)
    weights, quality_s = carol_weights(cfg, sources, context_weights, seed, parts)
    if cfg.quality_eta > 0:
        timings["quality_s"] = quality_s
    for method in methods(cfg, len(sources), weights):
        part = method_part(cfg, sources, method, seed, parts, models, progress, recorder)
        curves[method.name] = part["curve"]
        results[method.name] = [EpisodeResult(**r) for r in part["results"]]
        timings[f"adapt_{method.name}_s"] = part["time_s"]
    timings["total_s"] = sum(timings.values())
    return SeedResult(seed, context_weights, weights, curves, results, timings)
