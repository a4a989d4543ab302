"""PPO sources for CarRacing with friction, on the feature observation, plus their transition models.

Each source folder holds what :func:`carol.load_source` reads (model.zip, transition.pt, source.json) and a
model_card.json (command, seed, steps, settings, own-friction returns, wall time, versions, git commit).
Training keeps a checkpoint (experiments.lunarlander.checkpoints) and a rerun continues from it.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import carol
from experiments.carracing.env import make_car_racing
from experiments.carracing.settings import EVAL_SEED, SPEED_GYRO_DIMS, SourceSettings
from experiments.carracing.transitions import collect_on_road
from experiments.lunarlander import checkpoints


def build_model(settings: SourceSettings, friction: float) -> PPO:
    """An untrained SB3 PPO (MLP actor and critic) on ``n_envs`` copies of the task, seeded."""
    policy_kwargs = {"net_arch": list(settings.net), "log_std_init": settings.ppo.log_std_init}
    env = training_env(settings, friction)
    return PPO("MlpPolicy", env, **settings.ppo.sb3_kwargs(), policy_kwargs=policy_kwargs, seed=settings.seed,
               device="cpu", verbose=0)  # fmt: skip


def training_env(settings: SourceSettings, friction: float) -> Any:
    """``n_envs`` copies of the task in one process (SB3's DummyVecEnv, Monitor-wrapped, seeded)."""
    return make_vec_env(lambda: make_car_racing(friction), n_envs=settings.n_envs, seed=settings.seed)


class _ProgressLog(BaseCallback):
    """Prints the mean return of the last 40 training episodes every ``every`` env steps."""

    def __init__(self, every: int, label: str) -> None:
        super().__init__()
        self.every, self.label, self.returns = every, label, []
        self.start, self.start_steps = time.perf_counter(), 0

    def _on_training_start(self) -> None:
        self.start_steps = self.num_timesteps  # a resumed run starts here

    def _on_step(self) -> bool:
        self.returns += [info["episode"]["r"] for info in self.locals["infos"] if "episode" in info]
        if self.num_timesteps % self.every == 0:
            mean = f"{np.mean(self.returns[-40:]):7.1f}" if self.returns else "    n/a"
            rate = (self.num_timesteps - self.start_steps) / (time.perf_counter() - self.start)
            print(f"[{self.label}] {self.num_timesteps:>8d} steps  train return (last 40) {mean}  {rate:5.0f} steps/s",
                  flush=True)  # fmt: skip
        return True


def evaluate_returns(model: Any, friction: float, episodes: int, seed: int, deterministic: bool = True) -> list[float]:
    """Episode returns of ``model`` on road friction ``friction``, reset seeds seed..; its mean action with
    ``deterministic``, else actions sampled from the policy (torch seeded with the reset seed per episode)."""
    env = make_car_racing(friction)
    returns = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        torch.manual_seed(seed + k)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=deterministic)
            obs, reward, terminated, truncated, _ = env.step(action)
            total, done = total + float(reward), terminated or truncated
        returns.append(total)
    return returns


def return_summary(returns: list[float]) -> dict[str, float]:
    """Mean, std, min and max of episode returns."""
    arr = np.asarray(returns, dtype=np.float64)
    return {"mean": round(float(arr.mean()), 2), "std": round(float(arr.std()), 2), "min": round(float(arr.min()), 2),
            "max": round(float(arr.max()), 2), "episodes": len(returns)}  # fmt: skip


def fit_transition(friction: float, steps: int, epochs: int, seed: int) -> tuple[carol.TransitionModel, dict]:
    """The paper's transition model (speed, gyroscope, action) -> next (speed, gyroscope), MLP {16, 32, 16},
    fit on the on-road explorer transitions of ``steps`` env steps (transitions.collect_on_road); and its
    model-card entry."""
    torch.set_num_threads(1)
    data = collect_on_road(make_car_racing(friction), steps, seed=seed + 7)
    model, report = carol.fit_transition_model(
        data.obs, data.actions, data.next_obs, epochs=epochs, seed=seed, input_dims=SPEED_GYRO_DIMS,
        target_dims=SPEED_GYRO_DIMS,
    )  # fmt: skip
    card = {"input_dims": list(SPEED_GYRO_DIMS), "target_dims": list(SPEED_GYRO_DIMS), "hidden": list(model.hidden),
            "data": f"on-road transitions of {steps} explorer steps (seed {seed + 7})",
            "samples": report.n_train + report.n_val, "val_mse_raw": report.val_mse,
            "val_nochange_mse_raw": report.val_nochange_mse}  # fmt: skip
    return model, card


def _start_or_resume(settings: SourceSettings, friction: float, folder: Path, label: str) -> tuple[PPO, dict]:
    """The model to train: from the checkpoint in ``folder`` (same settings, else ValueError) or new."""
    state = checkpoints.read_state(folder)
    if state is None:
        return build_model(settings, friction), {"steps": 0, "train_seconds": 0.0}
    if not checkpoints.same_settings(state, settings):
        raise ValueError(f"{folder} holds a checkpoint made with other settings")
    model, state = checkpoints.restore(folder, PPO, training_env(settings, friction))
    print(f"[{label}] resuming from the checkpoint at {state['steps']} steps", flush=True)
    return model, state


def train_source(name: str, friction: float, settings: SourceSettings, out: Path, *,
                 progress_every: int = 20_480) -> dict[str, Any]:  # fmt: skip
    """Train (resuming a checkpoint), fit the transition model, evaluate and save one source into ``out``;
    returns the card body. The final state stays as the checkpoint (PPO keeps no replay buffer: it is about
    the size of model.zip), so a rerun with more --timesteps continues the same run."""
    torch.set_num_threads(1)
    folder = checkpoints.checkpoint_folder(out)
    model, state = _start_or_resume(settings, friction, folder, name)
    saver = checkpoints.CheckpointEvery(folder, settings, settings.checkpoint_every, state["train_seconds"])
    if settings.timesteps > state["steps"]:
        model.learn(settings.timesteps - state["steps"], reset_num_timesteps=state["steps"] == 0,
                    callback=[_ProgressLog(progress_every, name), saver])  # fmt: skip
    train_seconds = saver.train_seconds()
    transition, transition_card = fit_transition(friction, settings.transition_steps, settings.transition_epochs,
                                                 settings.seed)  # fmt: skip
    carol.save_source(carol.Source(name, model, transition), out)
    checkpoints.save(folder, model, settings, train_seconds)
    returns = evaluate_returns(model, friction, settings.eval_episodes, EVAL_SEED)
    return {
        "name": name, "task": {"road_friction": friction}, "algorithm": "PPO", "observation": "features",
        "network": {"hidden": list(settings.net), "activation": "Tanh", "optimizer": "adam"},
        "resumed_from_steps": state["steps"] or None, "final_steps": int(model.num_timesteps),
        "settings": asdict(settings), "train_seconds": round(train_seconds, 1),
        "own_task_return": return_summary(returns), "own_task_episode_returns": [round(r, 2) for r in returns],
        "evaluation": f"{settings.eval_episodes} deterministic episodes, reset seeds {EVAL_SEED}..",
        "transition_model": transition_card, **sampled_evaluation(model, friction, settings.eval_episodes),
    }  # fmt: skip


def sampled_evaluation(model: Any, friction: float, episodes: int) -> dict[str, Any]:
    """The card's second evaluation: the same episodes with actions sampled from the policy (torch seeded with
    each reset seed), the policy as PPO trained it."""
    returns = evaluate_returns(model, friction, episodes, EVAL_SEED, deterministic=False)
    return {"own_task_return_sampled": return_summary(returns),
            "own_task_episode_returns_sampled": [round(r, 2) for r in returns]}  # fmt: skip
