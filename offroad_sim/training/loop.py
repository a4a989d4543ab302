"""The PPO training loop behind `python -m offroad_sim.train`: evaluation, checkpoints, stop signals.

A run folder holds config.json (the run's TrainConfig, versions, git commit, and one entry per resume),
progress.csv (SB3's training log), eval.csv (one row per periodic evaluation), checkpoints/latest.zip and,
when done, final_model.zip and summary.json (strict JSON, with the final model's evaluation). Observations
are bounded by construction, so no normalisation statistics exist: the zips work on raw env observations.
Resume: offroad_sim.training.resume.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shlex
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from tqdm import tqdm

from carol import deterministic_action
from offroad_sim import seeds
from offroad_sim.config import OffroadNavConfig
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import run_episode, summarise
from offroad_sim.training.config import FINAL_MODEL, TrainConfig
from offroad_sim.training.logs import AppendingCSV, append_eval_row, restore_pending_log
from offroad_sim.training.resume import ResumablePPO, resume_model, save_checkpoint
from offroad_sim.training.vec_env import make_vec_env, model_vec_env
from runkit.atomic import atomic_write
from runkit.interrupts import Interrupted, StopSignals
from runkit.provenance import git_commit, versions
from runkit.runs import prepare_output_dir, write_json, write_strict_json


class StopTraining(Exception):
    """Raised at an iteration boundary, after the checkpoint, when a stop signal has arrived."""


class EvalAndCheckpoint(BaseCallback):
    """Evaluates every `eval_every` env steps on fixed seeds; checkpoints every `checkpoint_every` env steps at
    the next iteration boundary, and stops there once a stop signal has arrived."""

    def __init__(self, out: Path, cfg: TrainConfig, stop: StopSignals, recorder=None, resumed=None) -> None:
        super().__init__()
        self.out, self.cfg, self.stop, self.recorder = out, cfg, stop, recorder  # recorder: viz.EpisodeRecorder
        self.eval_env = OffroadNavEnv(terrain=cfg.terrain, friction=cfg.friction)
        schedule = resumed["schedule"] if resumed else {"eval": cfg.eval_every, "checkpoint": cfg.checkpoint_every}
        self.next_eval, self.next_checkpoint = schedule["eval"], schedule["checkpoint"]

    def _on_rollout_start(self) -> None:
        if self.stop.requested or self.num_timesteps >= self.next_checkpoint:
            while self.next_checkpoint <= self.num_timesteps:
                self.next_checkpoint += self.cfg.checkpoint_every
            save_checkpoint(self.model, self.out, self.schedule)
        if self.stop.requested:
            raise StopTraining

    @property
    def schedule(self) -> dict[str, int]:
        """The env steps of the next evaluation and checkpoint (saved with a checkpoint)."""
        return {"eval": self.next_eval, "checkpoint": self.next_checkpoint}

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_eval:
            self.evaluate()
            self.next_eval += self.cfg.eval_every
        return True

    def evaluate(self, final: bool = False) -> dict[str, float]:
        """One evaluation on the fixed seeds: a row of eval.csv, the logger and the recording; the `final` one
        (of the final model, after its last update) goes to summary.json only."""
        act, results = deterministic_action(self.model), []
        for i in range(self.cfg.eval_episodes):
            seed = seeds.TRAIN_EVAL + i
            if self.recorder is not None and i == 0:  # one recorded episode per evaluation
                from offroad_sim.viz import record_episode

                label = f"t{self.num_timesteps}-seed{seed}"
                results.append(record_episode(self.eval_env, act, seed, self.recorder, label=label))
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
        tqdm.write(eval_line(row, "final eval" if final else "eval"))
        if final:
            return row
        append_eval_row(self.out / "eval.csv", row)
        for key, value in row.items():
            self.logger.record(f"eval/{key}", value)
        if self.recorder is not None:
            self.recorder.log_iteration(self.num_timesteps, row)
        return row


def eval_line(row: dict[str, float], what: str = "eval") -> str:
    """The printed line of one evaluation row (time to goal over the successful episodes, when there are any)."""
    time_to_goal = "no successes" if math.isnan(row["time_mean"]) else f"time to goal {row['time_mean']:.1f} s"
    return (f"[{what} @ {row['timesteps']}] success {row['success_rate']:.2f}  |roll| {row['roll_mean']:.1f}  "
            f"|pitch| {row['pitch_mean']:.1f} deg  {time_to_goal}  return {row['return_mean']:.1f}")  # fmt: skip


def write_summary(out: Path, summary: dict[str, Any]) -> None:
    """out/summary.json as strict JSON: a NaN (a mean over no episodes) is written as null."""
    write_strict_json(out / "summary.json", summary)


def new_model(cfg: TrainConfig, venv) -> ResumablePPO:
    """A fresh PPO learner for `cfg` on `venv`."""
    ppo = cfg.ppo
    return ResumablePPO(
        "MlpPolicy",
        venv,
        **dataclasses.replace(ppo, batch_size=cfg.minibatch).sb3_kwargs(),
        seed=cfg.seed,
        device="cpu",
        policy_kwargs={
            "net_arch": list(ppo.net_arch),
            "log_std_init": ppo.log_std_init,
            # SB3's Adam settings (eps 1e-5), with torch's fused CPU kernel: the same update, faster.
            "optimizer_kwargs": {"eps": 1e-5, "fused": True},
        },  # fmt: skip
    )


def record_start(out: Path, cfg: TrainConfig, command: str) -> None:
    """Write config.json for a new run."""
    write_json(
        out / "config.json",
        {
            "command": command,
            "config": cfg.to_dict(),
            "env": dataclasses.asdict(OffroadNavConfig()),
            "versions": versions(),
            "git_commit": git_commit(),
            "resumes": [],
        },
    )


def record_resume(out: Path, cfg: TrainConfig, command: str, from_timesteps: int) -> None:
    """Append this resume to config.json (the original config stays as it was recorded)."""
    config = json.loads((out / "config.json").read_text())
    config.setdefault("resumes", []).append(
        {
            "command": command,
            "from_timesteps": from_timesteps,
            "timesteps": cfg.timesteps,
            "versions": versions(),
            "git_commit": git_commit(),
            "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
    )
    write_json(out / "config.json", config)


def start_model(cfg: TrainConfig, out: Path, command: str, resume: bool) -> tuple[ResumablePPO, dict | None]:
    """(the learner, its resume state or None): a new one recorded in out/config.json, or, with `resume`, the
    one of out's checkpoint with this resume recorded; either logging to out/progress.csv."""
    if resume:
        model, state = resume_model(out)
        record_resume(out, cfg, command, state["num_timesteps"])
    else:
        model, state = new_model(cfg, make_vec_env(cfg.terrain, cfg.n_envs, cfg.seed, cfg.friction)), None
        record_start(out, cfg, command)
    model.set_logger(Logger(str(out), [AppendingCSV(out / "progress.csv")]))
    if state is not None:
        restore_pending_log(model.logger, state["pending_log"])
    return model, state


def train(
    cfg: TrainConfig,
    out: Path | None = None,
    command: str | None = None,
    resume: bool = False,
    progress: bool = True,
    rerun: str | None = None,
) -> Path:
    """Train (or, with `resume`, continue from out/checkpoints/latest.zip) PPO as `cfg` says in run folder `out`
    (default runs/train-<terrain>-seed<seed>; a new run's must be empty or absent); returns the path of
    final_model.zip. `command` is recorded in config.json (default: the equivalent `python -m offroad_sim.train`
    command line). A stop signal (SIGINT, SIGTERM) ends the run at the next iteration boundary with a checkpoint
    (exit code 128 + signal); a second one at once, keeping the last checkpoint."""
    from offroad_sim.training.runs import default_out
    from offroad_sim.training.sweep import config_flags

    out = default_out(cfg) if out is None else out
    if command is None:
        command = "python -m offroad_sim.train " + shlex.join([*config_flags(cfg), "--out", str(out)])
    if not resume:
        prepare_output_dir(out, force=False)
    torch.set_num_threads(1)  # the update of these small nets is no faster on 2 threads (docs/scale.md)
    notice = "stopping at the end of this PPO iteration with a checkpoint (send it again to stop at once)"
    with StopSignals(deferred=True, notice=notice) as stop:
        model, state = start_model(cfg, out, command, resume)
        recorder = None
        if rerun is not None:
            from offroad_sim.viz import EpisodeRecorder

            recorder = EpisodeRecorder(rerun, name=f"train-{cfg.terrain}")
        callback = EvalAndCheckpoint(out, cfg, stop, recorder, state)
        started = time.perf_counter()
        try:
            model.learn(
                total_timesteps=cfg.timesteps - model.num_timesteps,
                callback=callback,
                reset_num_timesteps=not resume,
                progress_bar=progress,
            )
            save_checkpoint(model, out, callback.schedule)  # lets a later, longer --timesteps continue exactly
        except StopTraining:
            _stopped(out, f"stopped at {model.num_timesteps} steps with a checkpoint", recorder)
            raise SystemExit(stop.exit_code) from None
        except (Interrupted, KeyboardInterrupt):  # a second stop signal
            _stopped(out, "stopped at once; the last checkpoint is kept", recorder)
            raise SystemExit(stop.exit_code) from None
        finally:
            model_vec_env(model).close()  # bounded: SafeSubprocVecEnv terminates a worker that does not answer
    final = out / FINAL_MODEL
    atomic_write(final, model.save)
    previous = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    final_eval = callback.evaluate(final=True)
    if recorder is not None:
        recorder.close()
        print(f"recording: {recorder.path}")
    wall = round(previous.get("wall_time_s", 0.0) + time.perf_counter() - started, 1)
    write_summary(out, {"timesteps": int(model.num_timesteps), "final_eval": final_eval, "wall_time_s": wall})
    print(f"trained {model.num_timesteps} steps; model: {final}")
    return final


def _stopped(out: Path, what: str, recorder) -> None:
    if recorder is not None:
        recorder.close()  # writes the .rrd footer
    print(f"\n{what}; resume with: python -m offroad_sim.train --resume {out}", flush=True)


def run_planned(
    cfg: TrainConfig,
    out: Path,
    resume: bool | None,
    command: str | None = None,
    export: Path | None = None,
    force: bool = False,
    progress: bool = True,
    rerun: str | None = None,
) -> Path:
    """Carry out a run of offroad_sim.training.runs.plan_run: train it anew in `out` (emptied first with `force`),
    continue it from its checkpoint, or keep it as it stands when finished (resume? None); then, with `export`,
    publish its final model as a source in that folder (offroad_sim.sources.export.export_source). Returns the
    final model's path; `command` and `rerun` as in `train`."""
    from offroad_sim.training.runs import finished_steps

    if resume is None:
        print(f"run {out} is complete at {finished_steps(out)} steps; give a larger --timesteps to train it longer")
        model_path = out / FINAL_MODEL
    else:
        if not resume:
            prepare_output_dir(out, force)
        model_path = train(cfg, out, command, resume=resume, progress=progress, rerun=rerun)
    if export is not None:
        from offroad_sim.sources.export import export_source

        export_source(model_path, terrain=cfg.terrain, out_dir=export, seed=cfg.seed, force=True,
                      train_config=out / "config.json", friction=cfg.friction, progress=progress)  # fmt: skip
    return model_path
