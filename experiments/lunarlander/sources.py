"""Source knowledge for LunarLander: TD3 (continuous) or DQN (discrete) per source task, plus transition models.

Each source folder holds what :func:`carol.load_source` reads (model.zip, transition.pt, source.json) and a
model_card.json (command, seed, steps, hyperparameters, own-task return, package versions, git commit).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from stable_baselines3 import DQN, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise

import carol
from experiments.lunarlander.env import make_lunar_lander
from experiments.lunarlander.tasks import Task
from experiments.lunarlander.transitions import TRANSITION_TARGET_DIMS, collect_airborne

Algorithm = Literal["td3", "dqn"]

#: The paper's source network (actor and critic / Q-network hidden layers), Sec. V-B.
SOURCE_NET = (96, 192, 96)
#: The lander's episodes: LunarLander-v3's own limit.
SOURCE_EPISODE_STEPS = 1000
#: A LunarLander episode with at least this return counts as solved (gymnasium's threshold).
SOLVED_RETURN = 200.0


@dataclass(frozen=True)
class SourceSettings:
    """Hyperparameters of one source run (paper: AdamW, lr 4e-4, gamma 0.98; the rest chosen for the budget)."""

    algorithm: Algorithm
    timesteps: int
    seed: int = 0
    learning_rate: float = 4e-4
    gamma: float = 0.98
    batch_size: int = 128
    train_freq: int = 2
    gradient_steps: int = 1
    learning_starts: int = 5000
    buffer_size: int = 200_000
    exploration_std: float = 0.1  # TD3 Gaussian action noise, action units
    exploration_fraction: float = 0.12  # DQN epsilon schedule
    exploration_final_eps: float = 0.05
    target_update_interval: int = 250  # DQN
    transition_steps: int = 20_000
    transition_epochs: int = 60
    eval_episodes: int = 20


def continuous(algorithm: str) -> bool:
    """TD3 sources act in the continuous lander, DQN sources in the discrete one."""
    return algorithm == "td3"


def build_model(settings: SourceSettings, task: Task, net: tuple[int, ...] = SOURCE_NET) -> BaseAlgorithm:
    """An untrained SB3 TD3 / DQN on task (g, F_w) with the paper's network and optimiser."""
    env = make_lunar_lander(*task, continuous=continuous(settings.algorithm), max_episode_steps=SOURCE_EPISODE_STEPS)
    policy_kwargs = {"net_arch": list(net), "optimizer_class": torch.optim.AdamW}
    common: dict[str, Any] = {
        "learning_rate": settings.learning_rate,
        "gamma": settings.gamma,
        "batch_size": settings.batch_size,
        "train_freq": settings.train_freq,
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

    def _on_step(self) -> bool:
        self._ret += float(self.locals["rewards"][0])
        if self.locals["dones"][0]:
            self.returns.append(self._ret)
            self._ret = 0.0
        if self.num_timesteps % self.every == 0:
            recent = self.returns[-20:]
            mean = f"{np.mean(recent):8.1f}" if recent else "     n/a"
            rate = self.num_timesteps / (time.perf_counter() - self.start)
            print(f"[{self.label}] {self.num_timesteps:>8d} steps  train return (last 20) {mean}  {rate:5.0f} steps/s",
                  flush=True)
        return True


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
    model: BaseAlgorithm, task: Task, algorithm: str, episodes: int, seed: int,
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


def transition_card(transition: carol.TransitionModel, report: carol.TransitionFitReport,
                    settings: SourceSettings) -> dict[str, Any]:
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
    """Train, fit the transition model, evaluate and save one source into ``out``; returns the card body."""
    torch.set_num_threads(1)
    start = time.perf_counter()
    model = build_model(settings, task)
    model.learn(settings.timesteps, callback=_ProgressLog(progress_every, f"{settings.algorithm} {name}"))
    train_seconds = time.perf_counter() - start
    transition, report = fit_source_transition(model, settings, task)
    carol.save_source(carol.Source(name, model, transition), out)
    returns = evaluate_returns(model, task, settings.algorithm, settings.eval_episodes, seed=10_000)
    return {
        "name": name,
        "task": {"gravity": task[0], "wind_power": task[1]},
        "algorithm": settings.algorithm.upper(),
        "network": {"hidden": list(SOURCE_NET), "activation": "ReLU", "optimizer": "AdamW"},
        "settings": asdict(settings),
        "train_seconds": round(train_seconds, 1),
        "own_task_return": return_summary(returns),
        "own_task_episode_returns": [round(r, 4) for r in returns],
        "evaluation": f"{settings.eval_episodes} deterministic episodes, reset seeds 10000..",
        "transition_model": transition_card(transition, report, settings),
    }
