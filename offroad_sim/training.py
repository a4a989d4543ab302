"""PPO source training behind `python -m offroad_sim.train`: typed config, logs, exact resume.

A run folder holds config.json (the run's TrainConfig, versions, git commit, and one entry per resume),
progress.csv (SB3's training log), eval.csv (periodic evaluation), checkpoints/latest.zip and, when done,
final_model.zip and summary.json.

Checkpoints are taken between PPO iterations (after an update, before the next rollout), the only point
where nothing is half done. Besides the SB3 model (parameters, optimizer, step count, episode buffers and
the last observation) a checkpoint zip carries `resume_state.pkl`: every env's complete state, the torch /
numpy / Python random states and how many log rows existed. Resuming from it continues the run exactly:
the final model and every log row equal an uninterrupted run's (wall-clock columns aside).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import pickle
import random
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat, Logger
from tqdm import tqdm

from offroad_sim.config import OffroadNavConfig
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import deterministic_policy, run_episode, summarise
from offroad_sim.training_config import TrainConfig
from offroad_sim.training_env import make_vec_env, restore_vec_env, snapshot_vec_env
from runkit.atomic import atomic_write
from runkit.interrupts import Interrupted, StopSignals
from runkit.provenance import git_commit, versions
from runkit.runs import write_json

EVAL_SEED_OFFSET = 10_000
"""Evaluation episode i during training uses env.reset(seed=EVAL_SEED_OFFSET + i)."""

CHECKPOINT = Path("checkpoints") / "latest.zip"
"""The checkpoint inside a run folder."""
RESUME_STATE = "resume_state.pkl"
"""The member of a checkpoint zip that holds what SB3 does not save (SB3's load ignores it)."""
LOGS = ("progress.csv", "eval.csv")
"""The run's CSV logs (one header line, then one row per PPO iteration / evaluation)."""
EVAL_FIELDS = ("timesteps", "success_rate", "roll_mean", "pitch_mean", "time_mean", "return_mean")


class ResumablePPO(PPO):
    """PPO whose logged `time/iterations` counts every iteration of the run, across resumes."""

    def dump_logs(self, iteration: int = 0) -> None:  # SB3 override: `iteration` restarts at each learn()
        super().dump_logs(self._n_updates // self.n_epochs + 1)


class StopTraining(Exception):
    """Raised at an iteration boundary, after the checkpoint, when a stop signal has arrived."""


class AppendingCSV(CSVOutputFormat):
    """SB3's CSV log writer continuing an existing file (SB3's own truncates it)."""

    def __init__(self, path: Path) -> None:  # SB3 override: open for appending, adopt the existing header
        path.touch()
        self.file = open(path, "r+")  # not "a": SB3 rewrites the header in place when new keys appear
        header = self.file.readline().strip()
        self.keys = header.split(",") if header else []
        self.file.seek(0, io.SEEK_END)
        self.separator, self.quotechar = ",", '"'


def _data_rows(path: Path) -> int:
    """Rows after the header of a CSV log (0 if missing)."""
    if not path.is_file():
        return 0
    with open(path) as handle:
        return max(0, sum(1 for _ in handle) - 1)


def rewind_log(path: Path, rows: int, tag: str) -> None:
    """Keep the header and the first `rows` rows of `path`; the rows after them (written after the checkpoint,
    and about to be recomputed identically) move to `<stem>.after-<tag>.csv` beside it, so none is lost."""
    if not path.is_file():
        return
    lines = path.read_text().splitlines(keepends=True)
    head, tail = lines[: rows + 1], lines[rows + 1 :]
    if tail:
        (path.parent / f"{path.stem}.after-{tag}.csv").write_text("".join(lines[:1] + tail))
    atomic_write(path, lambda f: f.write("".join(head).encode()))


def append_eval_row(path: Path, row: dict[str, float]) -> None:
    """Append one evaluation row to eval.csv (header first if the file is new)."""
    new = not path.is_file() or path.stat().st_size == 0
    with open(path, "a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=EVAL_FIELDS, extrasaction="ignore")
        if new:
            writer.writeheader()
        writer.writerow(row)


def save_checkpoint(model: PPO, out: Path, callback: EvalAndCheckpoint) -> None:
    """Write out/checkpoints/latest.zip atomically: the SB3 model plus RESUME_STATE."""
    state = {
        "num_timesteps": int(model.num_timesteps),
        "env_snapshots": snapshot_vec_env(model.get_env()),
        "rng": {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()},
        "log_rows": {name: _data_rows(out / name) for name in LOGS},
        "pending_log": _pending_log(model.logger),
        "next_eval": callback.next_eval,
        "next_checkpoint": callback.next_checkpoint,
    }
    buffer = io.BytesIO()
    model.save(buffer)
    with zipfile.ZipFile(buffer, "a") as archive:
        archive.writestr(RESUME_STATE, pickle.dumps(state))
    atomic_write(out / CHECKPOINT, lambda f: f.write(buffer.getvalue()))


_PENDING = ("name_to_value", "name_to_count", "name_to_excluded")


def _pending_log(logger: Logger) -> dict[str, dict]:
    """What the SB3 logger holds for its next row (the last update's train/* values are dumped with the next
    iteration's row)."""
    return {name: dict(getattr(logger, name)) for name in _PENDING}


def read_resume_state(checkpoint: Path) -> dict[str, Any]:
    """The RESUME_STATE of a checkpoint zip (KeyError if it has none)."""
    with zipfile.ZipFile(checkpoint) as archive:
        return pickle.loads(archive.read(RESUME_STATE))


class EvalAndCheckpoint(BaseCallback):
    """Evaluates every `eval_every` env steps on fixed seeds; checkpoints every `checkpoint_every` env steps at
    the next iteration boundary, and stops there once a stop signal has arrived."""

    def __init__(self, out: Path, cfg: TrainConfig, stop: StopSignals, recorder=None, resumed=None) -> None:
        super().__init__()
        self.out, self.cfg, self.stop, self.recorder = out, cfg, stop, recorder  # recorder: viz.EpisodeRecorder
        self.eval_env = OffroadNavEnv(terrain=cfg.terrain, friction=cfg.friction)
        self.next_eval = resumed["next_eval"] if resumed else cfg.eval_every
        self.next_checkpoint = resumed["next_checkpoint"] if resumed else cfg.checkpoint_every

    def _on_rollout_start(self) -> None:
        if self.stop.requested or self.num_timesteps >= self.next_checkpoint:
            while self.next_checkpoint <= self.num_timesteps:
                self.next_checkpoint += self.cfg.checkpoint_every
            save_checkpoint(self.model, self.out, self)
        if self.stop.requested:
            raise StopTraining

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next_eval:
            self.evaluate()
            self.next_eval += self.cfg.eval_every
        return True

    def evaluate(self) -> dict[str, float]:
        act, results = deterministic_policy(self.model), []
        for i in range(self.cfg.eval_episodes):
            seed = EVAL_SEED_OFFSET + i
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
        append_eval_row(self.out / "eval.csv", row)
        for key, value in row.items():
            self.logger.record(f"eval/{key}", value)
        if self.recorder is not None:
            self.recorder.log_iteration(self.num_timesteps, row)
        tqdm.write(
            f"[eval @ {self.num_timesteps}] success {s['success_rate']:.2f}  |roll| {s['roll_mean']:.1f}  "
            f"|pitch| {s['pitch_mean']:.1f} deg  time {s['time_mean']:.1f} s  return {row['return_mean']:.1f}"
        )
        return row


def new_model(cfg: TrainConfig, venv) -> ResumablePPO:
    """A fresh PPO learner for `cfg` on `venv`."""
    ppo = cfg.ppo
    return ResumablePPO(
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
        seed=cfg.seed,
        device="cpu",
        policy_kwargs={"net_arch": list(ppo.net_arch), "log_std_init": ppo.log_std_init},
    )


def resume_model(out: Path) -> tuple[ResumablePPO, dict[str, Any]]:
    """The learner, its envs and its random generators exactly as at the run's checkpoint, the logs rewound to
    it; returns (model, resume state)."""
    state = read_resume_state(out / CHECKPOINT)
    for name in LOGS:
        rewind_log(out / name, state["log_rows"][name], tag=str(state["num_timesteps"]))
    venv = restore_vec_env(state["env_snapshots"])
    # force_reset=False keeps the saved last observation: the envs continue mid-episode, as they were.
    model = ResumablePPO.load(out / CHECKPOINT, env=venv, device="cpu", force_reset=False)
    torch.set_rng_state(state["rng"]["torch"])  # after load, which reseeds the global generators
    np.random.set_state(state["rng"]["numpy"])
    random.setstate(state["rng"]["python"])
    return model, state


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


def train(
    cfg: TrainConfig,
    out: Path,
    command: str,
    resume: bool = False,
    progress: bool = True,
    rerun: str | None = None,
) -> Path:
    """Train (or, with `resume`, continue from out/checkpoints/latest.zip) PPO as `cfg` says; returns the path
    of final_model.zip. A stop signal (SIGINT, SIGTERM) ends the run at the next iteration boundary with a
    checkpoint (exit code 128 + signal); a second one at once, keeping the last checkpoint."""
    torch.set_num_threads(1)
    notice = "stopping at the end of this PPO iteration with a checkpoint (send it again to stop at once)"
    with StopSignals(deferred=True, notice=notice) as stop:
        if resume:
            model, state = resume_model(out)
            record_resume(out, cfg, command, state["num_timesteps"])
        else:
            model, state = new_model(cfg, make_vec_env(cfg.terrain, cfg.n_envs, cfg.seed, cfg.friction)), None
            record_start(out, cfg, command)
        model.set_logger(Logger(str(out), [AppendingCSV(out / "progress.csv")]))
        if state is not None:
            for name, values in state["pending_log"].items():
                getattr(model.logger, name).update(values)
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
            save_checkpoint(model, out, callback)  # lets a later, longer --timesteps continue exactly
        except StopTraining:
            _stopped(out, f"stopped at {model.num_timesteps} steps with a checkpoint", recorder)
            raise SystemExit(stop.exit_code) from None
        except (Interrupted, KeyboardInterrupt):  # a second stop signal
            _stopped(out, "stopped at once; the last checkpoint is kept", recorder)
            raise SystemExit(stop.exit_code) from None
        finally:
            model.get_env().close()  # bounded: SafeSubprocVecEnv terminates a worker that does not answer
    final = out / "final_model.zip"
    atomic_write(final, model.save)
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


def _stopped(out: Path, what: str, recorder) -> None:
    if recorder is not None:
        recorder.close()  # writes the .rrd footer
    print(f"\n{what}; resume with: python -m offroad_sim.train --resume {out}", flush=True)
