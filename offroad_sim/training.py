"""The PPO training loop behind `python -m offroad_sim.train` (callbacks, checkpoints, resume)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from tqdm import tqdm

from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import deterministic_policy, run_episode, summarise
from offroad_sim.runinfo import atomic_write, write_json
from offroad_sim.train import EVAL_SEED_OFFSET, PPOConfig, eval_row_writer, record_config
from offroad_sim.training_env import default_n_envs, make_vec_env


def save_model(model: PPO, path: Path) -> None:
    """Save an SB3 model atomically (SB3 itself writes in place)."""
    atomic_write(path, model.save)  # SB3 save accepts the open file


class EvalAndCheckpoint(BaseCallback):
    """Every `eval_every` env steps: evaluate on fixed seeds and log; every `checkpoint_every`: save."""

    def __init__(
        self,
        out: Path,
        terrain: str,
        friction: float | None,
        eval_every: int,
        eval_episodes: int,
        checkpoint_every: int,
        recorder=None,
    ) -> None:
        super().__init__()
        self.recorder = recorder  # an offroad_sim.viz.EpisodeRecorder, or None
        self.out, self.eval_every, self.eval_episodes, self.checkpoint_every = (
            out,
            eval_every,
            eval_episodes,
            checkpoint_every,
        )
        self.eval_env = OffroadNavEnv(terrain=terrain, friction=friction)
        self.write_row = eval_row_writer(out / "eval.csv")
        self._next_eval = self._next_checkpoint = 0

    def _on_training_start(self) -> None:
        self._next_eval = (self.num_timesteps // self.eval_every + 1) * self.eval_every
        self._next_checkpoint = (self.num_timesteps // self.checkpoint_every + 1) * self.checkpoint_every

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next_checkpoint:
            save_model(self.model, self.out / "checkpoints" / "latest.zip")
            self._next_checkpoint += self.checkpoint_every
        if self.num_timesteps >= self._next_eval:
            self.evaluate()
            self._next_eval += self.eval_every
        return True

    def evaluate(self) -> dict[str, float]:
        act, results = deterministic_policy(self.model), []
        for i in range(self.eval_episodes):
            seed = EVAL_SEED_OFFSET + i
            if self.recorder is not None and i == 0:  # one recorded episode per evaluation
                from offroad_sim.viz import record_episode

                results.append(
                    record_episode(self.eval_env, act, seed, self.recorder, label=f"t{self.num_timesteps}-seed{seed}")
                )
            else:
                results.append(run_episode(self.eval_env, act, seed))
        s = summarise(results)
        row = {
            "timesteps": self.num_timesteps,
            "success_rate": s["success_rate"],
            "roll_mean": s["roll_mean"],
            "pitch_mean": s["pitch_mean"],
            "time_mean": s["time_mean"],
            "return_mean": float(np.mean([r.episode_return for r in results])),
        }
        self.write_row(row)
        for key, value in row.items():
            self.logger.record(f"eval/{key}", value)
        if self.recorder is not None:
            self.recorder.log_iteration(self.num_timesteps, row)
        tqdm.write(
            f"[eval @ {self.num_timesteps}] success {s['success_rate']:.2f}  |roll| {s['roll_mean']:.1f}  "
            f"|pitch| {s['pitch_mean']:.1f} deg  time {s['time_mean']:.1f} s  return {row['return_mean']:.1f}"
        )
        return row


def train(args: argparse.Namespace, out: Path, ppo: PPOConfig) -> Path:
    """Train (or resume) PPO as `args` says; returns the path of final_model.zip."""
    torch.set_num_threads(1)
    n_envs = args.n_envs or default_n_envs()
    venv = make_vec_env(args.terrain, n_envs, args.seed, args.friction)
    record_config(out, args, ppo)
    if args.resume is not None:
        model = PPO.load(args.resume, env=venv, device="cpu")
    else:
        model = PPO(
            "MlpPolicy",
            venv,
            learning_rate=ppo.learning_rate,
            n_steps=ppo.n_steps,
            batch_size=ppo.batch_size,
            n_epochs=ppo.n_epochs,
            gamma=ppo.gamma,
            gae_lambda=ppo.gae_lambda,
            clip_range=ppo.clip_range,
            ent_coef=ppo.ent_coef,
            seed=args.seed,
            device="cpu",
            policy_kwargs={"net_arch": list(ppo.net_arch), "log_std_init": ppo.log_std_init},
        )
    model.set_logger(configure(str(out), ["csv"]))
    recorder = None
    if args.rerun is not None:
        from offroad_sim.viz import EpisodeRecorder

        recorder = EpisodeRecorder(args.rerun, name=f"train-{args.terrain}")
    callback = EvalAndCheckpoint(
        out, args.terrain, args.friction, args.eval_every, args.eval_episodes, args.checkpoint_every, recorder
    )
    remaining = args.timesteps - model.num_timesteps
    started = time.perf_counter()
    try:
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=callback,
                reset_num_timesteps=args.resume is None,
                progress_bar=not args.no_progress,
            )
    except KeyboardInterrupt:
        save_model(model, out / "checkpoints" / "latest.zip")
        if recorder is not None:
            recorder.close()  # writes the .rrd footer
        print(
            f"\ninterrupted at {model.num_timesteps} steps; resume with --resume {out / 'checkpoints' / 'latest.zip'}"
        )
        raise SystemExit(130) from None
    finally:
        venv.close()
    save_model(model, out / "checkpoints" / "latest.zip")
    final = out / "final_model.zip"
    save_model(model, final)
    previous = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    final_eval = callback.evaluate()
    if recorder is not None:
        recorder.close()
        print(f"recording: {recorder.path}")
    write_json(
        out / "summary.json",
        {
            "timesteps": int(model.num_timesteps),
            "final_eval": final_eval,
            "wall_time_s": round(previous.get("wall_time_s", 0.0) + time.perf_counter() - started, 1),
        },
    )
    print(f"trained {model.num_timesteps} steps; model: {final}")
    return final
