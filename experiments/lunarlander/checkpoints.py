"""Checkpoints of a source's training run, so that a stopped run continues where it stopped.

A source folder's ``checkpoint/`` holds ``model-<steps>.zip`` (the SB3 model with its optimiser state),
``buffer-<steps>.pkl`` (its replay buffer; off-policy models only) and ``state.json`` (the settings, the
steps and the training seconds so far), written in that order, each to a partial file renamed into place:
``state.json`` names the last complete pair, so a run killed while writing resumes from the pair before. A
resumed run continues the model, the optimiser, the replay buffer and the step count (hence the learning and
exploration schedules), but starts a new episode and new random streams: it is not bitwise the run that never
stopped.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from runkit.atomic import atomic_write

CHECKPOINT_DIR = "checkpoint"
STATE_FILE = "state.json"


def checkpoint_folder(source_folder: Path) -> Path:
    """Where the training run of the source in ``source_folder`` keeps its checkpoint."""
    return source_folder / CHECKPOINT_DIR


def read_state(folder: Path) -> dict[str, Any] | None:
    """The checkpoint's state (settings, steps, train_seconds, model, buffer), or None without a checkpoint."""
    path = folder / STATE_FILE
    return json.loads(path.read_text()) if path.is_file() else None


#: Settings a run may change when it resumes: its length (a run may go longer) and what happens outside the
#: training itself (the learning curve's and the card's evaluations, the transition model fitted at the end).
RESUME_FREE = (
    "timesteps",
    "eval_episodes",
    "curve_every",
    "curve_episodes",
    "keep_best",
    "transition_steps",
    "transition_epochs",
)


def same_settings(state: dict[str, Any], settings: Any) -> bool:
    """True when the checkpoint was made with ``settings`` (a dataclass), apart from those in RESUME_FREE."""
    made, now = dict(state["settings"]), asdict(settings)
    for key in RESUME_FREE:
        made.pop(key, None), now.pop(key, None)
    return json.loads(json.dumps(now)) == made


def save(folder: Path, model: BaseAlgorithm, settings: Any, train_seconds: float) -> None:
    """Write the model, its replay buffer (off-policy models; on-policy ones have none), then the state that
    names them; remove the pair before."""
    steps = int(model.num_timesteps)
    before = read_state(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files = {"model": (f"model-{steps}.zip", model.save)}
    if isinstance(model, OffPolicyAlgorithm):
        files["buffer"] = (f"buffer-{steps}.pkl", model.save_replay_buffer)
    for name, write in files.values():
        partial = folder / f".partial-{name}"  # SB3 closes the files it writes, so no atomic_write here
        write(partial)
        os.replace(partial, folder / name)
    state = {"settings": asdict(settings), "steps": steps, "train_seconds": round(train_seconds, 1),
             "buffer": None, **{key: name for key, (name, _) in files.items()}}  # fmt: skip
    atomic_write(folder / STATE_FILE, lambda f: f.write((json.dumps(state, indent=1) + "\n").encode()))
    if before is not None and before["steps"] != steps:
        for name in (before["model"], before["buffer"]):
            if name is not None:
                (folder / name).unlink(missing_ok=True)


def restore(folder: Path, model_class: type[BaseAlgorithm], env: Any, **overrides: Any) -> tuple[Any, dict]:
    """The model of the checkpoint in ``folder`` on ``env``, its replay buffer (if any) loaded, and the state."""
    state = read_state(folder)
    if state is None:
        raise FileNotFoundError(f"no checkpoint in {folder}")
    model = model_class.load(folder / state["model"], env=env, device="cpu", **overrides)
    if state["buffer"] is not None:
        model.load_replay_buffer(folder / state["buffer"])
    model._last_obs = None  # the saved observation belongs to the old env: the next learn() resets the new one
    return model, state


def remove(folder: Path) -> None:
    """Delete the checkpoint (its replay buffer is far too large to ship with a finished source)."""
    shutil.rmtree(folder, ignore_errors=True)


class CheckpointEvery(BaseCallback):
    """Saves a checkpoint (``save``) every ``every`` env steps; ``seconds_before``: training time of the
    run before this process."""

    def __init__(self, folder: Path, settings: Any, every: int, seconds_before: float = 0.0) -> None:
        super().__init__()
        self.folder, self.settings, self.every, self.seconds_before = folder, settings, every, seconds_before
        self.started = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            save(self.folder, self.model, self.settings, self.train_seconds())
        return True

    def train_seconds(self) -> float:
        """Training time of the whole run so far, seconds."""
        return self.seconds_before + time.perf_counter() - self.started
