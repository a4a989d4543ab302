"""Source knowledge for LunarLander: TD3 (continuous) or DQN (discrete) per source task, plus transition models.

Each source folder holds what :func:`carol.load_source` reads (model.zip, transition.pt, source.json) and a
model_card.json (command, seed, steps, hyperparameters, own-task return, package versions, git commit).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from stable_baselines3 import DQN, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise

import carol
from experiments.lunarlander import checkpoints
from experiments.lunarlander.env import make_lunar_lander
from experiments.lunarlander.settings import SOURCE_NET, Algorithm, SourceSettings
from experiments.lunarlander.tasks import Task
from experiments.lunarlander.transitions import TRANSITION_TARGET_DIMS, collect_airborne

#: The lander's episodes: LunarLander-v3's own limit.
SOURCE_EPISODE_STEPS = 1000
#: A LunarLander episode with at least this return counts as solved (gymnasium's threshold).
SOLVED_RETURN = 200.0


Recipe = Literal["paper", "zoo", "zoo-early"]

ZOO_RECIPES: dict[str, dict[str, Any]] = {
    "td3": {"timesteps": 300_000, "learning_rate": 1e-3, "gamma": 0.98, "batch_size": 256, "buffer_size": 200_000,
            "learning_starts": 10_000, "exploration_std": 0.1, "train_freq": 1, "train_freq_unit": "episode",
            "gradient_steps": -1, "net": (400, 300), "optimizer": "adam"},
    "dqn": {"timesteps": 150_000, "learning_rate": 8.8e-4, "gamma": 0.99, "batch_size": 32, "buffer_size": 1_000_000,
            "learning_starts": 0, "target_update_interval": 10_000, "train_freq": 16, "gradient_steps": -1,
            "exploration_fraction": 0.2, "exploration_final_eps": 0.1, "net": (256, 256), "optimizer": "adam"},
}  # fmt: skip
"""RL Baselines3 Zoo's tuned hyperparameters (hyperparams/td3.yml LunarLanderContinuous-v2, dqn.yml
LunarLander-v2; SB3's defaults where the zoo sets none: TD3's batch 256 and Adam)."""


ZOO_EARLY_RECIPES: dict[str, dict[str, Any]] = {
    "dqn": {"timesteps": 100_000, "learning_rate": 6.3e-4, "gamma": 0.99, "batch_size": 128, "buffer_size": 50_000,
            "learning_starts": 0, "target_update_interval": 250, "train_freq": 4, "gradient_steps": -1,
            "exploration_fraction": 0.12, "exploration_final_eps": 0.1, "net": (256, 256), "optimizer": "adam"},
}  # fmt: skip
"""An earlier version of the zoo's dqn.yml LunarLander-v2 entry (the one third-party code quotes as the zoo's
tuned LunarLander DQN; the zoo's current entry is ZOO_RECIPES["dqn"]). DQN only."""
RECIPES: dict[str, dict[str, dict[str, Any]]] = {"zoo": ZOO_RECIPES, "zoo-early": ZOO_EARLY_RECIPES}


def recipe_settings(
    recipe: Recipe,
    algorithm: Algorithm,
    *,
    timesteps: int | None = None,
    seed: int = 0,
    paper_net: bool = False,
    gamma: float | None = None,
) -> SourceSettings:
    """The settings of `recipe` ("paper": SourceSettings' defaults; "zoo", "zoo-early": RECIPES) for
    `algorithm`; `timesteps` replaces the recipe's env steps (required for "paper"), `paper_net` its network
    by the paper's {96, 192, 96}, `gamma` its discount. ValueError for a recipe that has no settings for
    `algorithm`."""
    if recipe != "paper" and algorithm not in RECIPES[recipe]:
        raise ValueError(f"recipe {recipe!r} has no {algorithm} settings (it has: {', '.join(RECIPES[recipe])})")
    values: dict[str, Any] = dict(RECIPES[recipe][algorithm]) if recipe != "paper" else {}
    if timesteps is not None:
        values["timesteps"] = timesteps
    if "timesteps" not in values:
        raise ValueError(f"recipe {recipe!r} needs timesteps")
    if paper_net:
        values["net"] = SOURCE_NET
    if gamma is not None:
        values["gamma"] = gamma
    return SourceSettings(algorithm=algorithm, seed=seed, **values)


def continuous(algorithm: str) -> bool:
    """TD3 sources act in the continuous lander, DQN sources in the discrete one."""
    return algorithm == "td3"


def source_env(settings: SourceSettings, task: Task) -> Any:
    """The lander of task (g, F_w) that a source of `settings` trains on."""
    return make_lunar_lander(*task, continuous=continuous(settings.algorithm), max_episode_steps=SOURCE_EPISODE_STEPS)


def build_model(settings: SourceSettings, task: Task) -> BaseAlgorithm:
    """An untrained SB3 TD3 / DQN on task (g, F_w) with the network and optimiser of `settings`."""
    env = source_env(settings, task)
    optimizer = {"adamw": torch.optim.AdamW, "adam": torch.optim.Adam}[settings.optimizer]
    policy_kwargs = {"net_arch": list(settings.net), "optimizer_class": optimizer}
    common: dict[str, Any] = {
        "learning_rate": settings.learning_rate,
        "gamma": settings.gamma,
        "batch_size": settings.batch_size,
        "train_freq": (settings.train_freq, settings.train_freq_unit),
        "gradient_steps": settings.gradient_steps,
        "learning_starts": settings.learning_starts,
        "buffer_size": settings.buffer_size,
        "policy_kwargs": policy_kwargs,
        "seed": settings.seed,
        "verbose": 0,
    }
    if settings.algorithm == "td3":
        noise = NormalActionNoise(np.zeros(2), settings.exploration_std * np.ones(2))
        return TD3("MlpPolicy", env, action_noise=noise, **common)
    return DQN(
        "MlpPolicy",
        env,
        exploration_fraction=settings.exploration_fraction,
        exploration_final_eps=settings.exploration_final_eps,
        target_update_interval=settings.target_update_interval,
        **common,
    )


class _ProgressLog(BaseCallback):
    """Prints the mean return of the last 20 training episodes every ``every`` steps."""

    def __init__(self, every: int, label: str) -> None:
        super().__init__()
        self.every, self.label, self.returns, self._ret, self.start = every, label, [], 0.0, time.perf_counter()
        self.start_steps = 0

    def _on_training_start(self) -> None:
        self.start_steps = self.num_timesteps  # a resumed run starts here

    def _on_step(self) -> bool:
        self._ret += float(self.locals["rewards"][0])
        if self.locals["dones"][0]:
            self.returns.append(self._ret)
            self._ret = 0.0
        if self.num_timesteps % self.every == 0:
            recent = self.returns[-20:]
            mean = f"{np.mean(recent):8.1f}" if recent else "     n/a"
            rate = (self.num_timesteps - self.start_steps) / (time.perf_counter() - self.start)
            print(
                f"[{self.label}] {self.num_timesteps:>8d} steps  train return (last 20) {mean}  {rate:5.0f} steps/s",
                flush=True,
            )
        return True


CURVE_FILE = "learning_curve.jsonl"
#: Reset seeds of the learning curve's episodes: CURVE_SEED.. at every point (apart from the card's 10,000..).
CURVE_SEED = 50_000


def curve_score(point: dict[str, Any]) -> tuple[float, float]:
    """How a learning-curve point ranks for `keep_best`: solved fraction, then mean return."""
    return (point["solved_fraction"], point["mean"])


def best_models(folder: Path) -> dict[int, Path]:
    """The models `keep_best` saved in a checkpoint folder, by env steps: each point that beat every earlier
    one, so the one with the most steps is the best."""
    return {int(p.stem.removeprefix("best-")): p for p in folder.glob("best-*.zip")}


class _LearningCurve(BaseCallback):
    """Every ``settings.curve_every`` env steps: the own-task return of ``settings.curve_episodes``
    deterministic episodes (reset seeds CURVE_SEED..), one JSON line appended to ``path``; with
    ``settings.keep_best`` the model is also saved beside it (best-STEPS.zip) whenever a point beats
    ``best`` (the curve_score of the best point so far)."""

    def __init__(self, path: Path, task: Task, settings: SourceSettings, best: tuple[float, float] | None) -> None:
        super().__init__()
        self.path, self.task, self.settings, self.best = path, task, settings, best

    def _on_step(self) -> bool:
        if self.settings.curve_every and self.num_timesteps % self.settings.curve_every == 0:
            returns = evaluate_returns(self.model, self.task, self.settings.algorithm, self.settings.curve_episodes,
                                       CURVE_SEED)  # fmt: skip
            point = {"steps": int(self.num_timesteps), **return_summary(returns)}
            with self.path.open("a") as f:
                f.write(json.dumps(point) + "\n")
            if self.settings.keep_best and (self.best is None or curve_score(point) > self.best):
                self.model.save(self.path.parent / f"best-{point['steps']}.zip")
                self.best = curve_score(point)
        return True


def read_curve(path: Path, up_to: int | None = None) -> list[dict[str, Any]]:
    """The learning curve's points in ``path`` (none if it is missing), those after ``up_to`` steps left out."""
    if not path.is_file():
        return []
    points = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return [p for p in points if up_to is None or p["steps"] <= up_to]


def _rewind_curve(folder: Path, steps: int) -> tuple[float, float] | None:
    """Take the learning curve in checkpoint folder ``folder`` back to the checkpoint at ``steps`` (0: none):
    drop its points and best models after it (the resumed run measures them again); returns the curve_score
    of the best model kept, None if there is none."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / CURVE_FILE
    kept = read_curve(path, up_to=steps)
    path.write_text("".join(json.dumps(p) + "\n" for p in kept))
    for at, model in best_models(folder).items():
        if at > steps:
            model.unlink()
    saved = best_models(folder)
    return next((curve_score(p) for p in kept if p["steps"] == max(saved)), None) if saved else None


def fit_source_transition(
    model: BaseAlgorithm, settings: SourceSettings, task: Task
) -> tuple[carol.TransitionModel, carol.TransitionFitReport]:
    """Transition model f(s, a) -> s'[0:6] of the source task, fit on the free-flight transitions of
    ``transition_steps`` uniform-random-action steps: the same behaviour that collects a target's context, so
    a source's prediction error on a target measures the difference in dynamics, not in state coverage."""
    env = make_lunar_lander(*task, continuous=continuous(settings.algorithm), max_episode_steps=SOURCE_EPISODE_STEPS)
    data = collect_airborne(env, settings.transition_steps, seed=settings.seed + 7)
    return carol.fit_transition_model(
        data.obs,
        data.actions,
        data.next_obs,
        epochs=settings.transition_epochs,
        seed=settings.seed,
        target_dims=TRANSITION_TARGET_DIMS,
        n_discrete_actions=None if continuous(settings.algorithm) else model.action_space.n,  # type: ignore[attr-defined]
    )


def evaluate_returns(
    model: BaseAlgorithm,
    task: Task,
    algorithm: str,
    episodes: int,
    seed: int,
    episode_steps: int = SOURCE_EPISODE_STEPS,
) -> list[float]:
    """Deterministic episode returns of ``model`` on task (g, F_w), reset seeds seed..seed+episodes-1."""
    env = make_lunar_lander(*task, continuous=continuous(algorithm), max_episode_steps=episode_steps)
    returns = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return returns


def return_summary(returns: list[float]) -> dict[str, float]:
    """Mean, std and solved fraction (return >= 200) of a list of episode returns."""
    arr = np.asarray(returns, dtype=np.float64)
    return {
        "mean": round(float(arr.mean()), 2),
        "std": round(float(arr.std()), 2),
        "solved_fraction": round(float((arr >= SOLVED_RETURN).mean()), 3),
        "episodes": len(returns),
    }


def transition_card(
    transition: carol.TransitionModel, report: carol.TransitionFitReport, settings: SourceSettings
) -> dict[str, Any]:
    """The model card's description of a fitted transition model."""
    return {
        "target_dims": list(TRANSITION_TARGET_DIMS),
        "hidden": list(transition.hidden),
        "data": f"free-flight transitions of {settings.transition_steps} uniform-random-action steps",
        "samples": report.n_train + report.n_val,
        "val_mse_raw": report.val_mse,
        "val_nochange_mse_raw": report.val_nochange_mse,
    }


def refit_transition(folder: Path, task: Task, settings: SourceSettings) -> dict[str, Any]:
    """Fit a new transition model for the trained source in ``folder`` and save it there; returns its card part."""
    torch.set_num_threads(1)
    source = carol.load_source(folder)
    transition, report = fit_source_transition(source.model, settings, task)
    carol.save_source(carol.Source(source.name, source.model, transition), folder)
    return transition_card(transition, report, settings)


def train_source(
    name: str, task: Task, settings: SourceSettings, out: Path, *, progress_every: int = 10_000
) -> dict[str, Any]:
    """Train, fit the transition model, evaluate and save one source into ``out``; returns the card body.
    Training keeps a checkpoint in ``out`` (experiments.lunarlander.checkpoints) and continues from it when
    there is one (made with the same settings; ValueError otherwise); it is removed when the source is saved."""
    torch.set_num_threads(1)
    folder = checkpoints.checkpoint_folder(out)
    state = checkpoints.read_state(folder)
    if state is None:
        model, steps_before, seconds_before = build_model(settings, task), 0, 0.0
    elif not checkpoints.same_settings(state, settings):
        raise ValueError(f"{folder} holds a checkpoint made with other settings")
    else:
        model, state = checkpoints.restore(folder, TD3 if continuous(settings.algorithm) else DQN,
                                           source_env(settings, task))  # fmt: skip
        if continuous(settings.algorithm):  # the noise object is not part of the saved model
            model.action_noise = NormalActionNoise(np.zeros(2), settings.exploration_std * np.ones(2))
        steps_before, seconds_before = state["steps"], state["train_seconds"]
        print(f"[{settings.algorithm} {name}] resuming from the checkpoint at {steps_before} steps", flush=True)
    saver = checkpoints.CheckpointEvery(folder, settings, settings.checkpoint_every, seconds_before)
    curve_path = folder / CURVE_FILE  # kept with the checkpoint until the card takes it
    best = _rewind_curve(folder, steps_before)
    if settings.timesteps > steps_before:
        log = _ProgressLog(progress_every, f"{settings.algorithm} {name}")
        model.learn(settings.timesteps - steps_before, reset_num_timesteps=steps_before == 0,
                    callback=[log, _LearningCurve(curve_path, task, settings, best), saver])  # fmt: skip
    train_seconds, final_steps = saver.train_seconds(), int(model.num_timesteps)
    selected = best_models(folder) if settings.keep_best else {}
    if selected:
        model = (TD3 if continuous(settings.algorithm) else DQN).load(
            selected[max(selected)], env=source_env(settings, task)
        )
    transition, report = fit_source_transition(model, settings, task)
    carol.save_source(carol.Source(name, model, transition), out)
    curve = read_curve(curve_path)
    checkpoints.remove(folder)
    returns = evaluate_returns(model, task, settings.algorithm, settings.eval_episodes, seed=10_000)
    return {
        "name": name,
        "task": {"gravity": task[0], "wind_power": task[1]},
        "algorithm": settings.algorithm.upper(),
        "network": {"hidden": list(settings.net), "activation": "ReLU", "optimizer": settings.optimizer},
        "resumed_from_steps": steps_before or None,
        "final_steps": final_steps,
        "shipped_steps": max(selected) if selected else final_steps,
        "settings": asdict(settings),
        "train_seconds": round(train_seconds, 1),
        "own_task_return": return_summary(returns),
        "own_task_episode_returns": [round(r, 4) for r in returns],
        "evaluation": f"{settings.eval_episodes} deterministic episodes, reset seeds 10000..",
        "learning_curve": curve,
        "transition_model": transition_card(transition, report, settings),
    }
