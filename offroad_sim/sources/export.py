"""Publish a trained PPO model as a CARoL source: policy zip + transition model + model card.

Used by `python -m offroad_sim.train --export DIR` and `python -m offroad_sim.context fit`.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from stable_baselines3 import PPO

from carol import Source, TransitionFitReport, deterministic_action, fit_transition_model, save_source
from offroad_sim import seeds
from offroad_sim.constants import POLICIES_DIR
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import run_episode, summarise
from offroad_sim.observation import OBS_DIM
from offroad_sim.sources.context_data import (
    CONTEXT_HIDDEN,
    CONTEXT_INPUT_DIMS,
    CONTEXT_NOISE_STD,
    CONTEXT_TARGET_DIMS,
    source_context_data,
)
from offroad_sim.terrain_code import load_shipped_encoder
from offroad_sim.terrain_code.weights import SHIPPED_WEIGHTS
from runkit.provenance import git_commit, versions
from runkit.runs import prepare_output_dir, write_strict_json
from terrains import CARD_PRESETS, PRESETS

CARD_EVAL_EPISODES = 50
"""Episodes per terrain in a model card's evaluation (reset seeds seeds.CARD_EVAL + 0..49)."""


def evaluate_on_presets(
    act, episodes: int = CARD_EVAL_EPISODES, friction: dict[str, float] | None = None, progress: bool = True
) -> dict[str, dict[str, Any]]:
    """Summary (success, roll, pitch, time) of `act` on each of CARD_PRESETS over reset seeds 0..episodes-1."""
    from tqdm import tqdm

    table = {}
    for name in CARD_PRESETS:
        env = OffroadNavEnv(terrain=name, friction=(friction or {}).get(name))
        reset_seeds = range(seeds.CARD_EVAL, seeds.CARD_EVAL + episodes)
        bar = tqdm(reset_seeds, desc=f"eval {name}", leave=False, disable=not progress)
        results = [run_episode(env, act, seed) for seed in bar]
        table[name] = summarise(results)
    return table


def fit_context(
    terrain: str,
    friction: float | None,
    seed: int,
    episodes: int = 60,
    epochs: int = 60,
    progress: bool = True,
):
    """Collect context data on `terrain` with the context explorer and fit the source's transition model
    (carol); returns (model, fit report, samples)."""
    data = source_context_data(terrain, friction, episodes, seeds.phase_seeds(seeds.SOURCE_CONTEXT, seed, episodes)[0],
                               progress)  # fmt: skip
    transition, report = fit_transition_model(
        data.obs,
        data.actions,
        data.next_obs,
        hidden=CONTEXT_HIDDEN,
        input_dims=CONTEXT_INPUT_DIMS,
        target_dims=CONTEXT_TARGET_DIMS,
        epochs=epochs,
        seed=seed,
    )
    return transition, report, len(data)


def _terrain_encoder_info() -> dict[str, str]:
    """Which terrain encoder (obs[0:16]) the env used: the shipped SWAE, identified by its code fingerprint."""
    encoder = load_shipped_encoder()
    return {"weights": str(SHIPPED_WEIGHTS.relative_to(POLICIES_DIR.parent)), "fingerprint": encoder.fingerprint}


def _transition_model_card(report: TransitionFitReport, samples: int, episodes: int) -> dict[str, Any]:
    """The model card's account of the transition model: its layout, its data (`samples` transitions from
    `episodes` context episodes) and its fit `report`."""
    return {
        "file": "transition.pt",
        "hidden": list(CONTEXT_HIDDEN),
        "input_dims": list(CONTEXT_INPUT_DIMS),
        "target_dims": list(CONTEXT_TARGET_DIMS),
        "samples": samples,
        "val_mse": report.val_mse,
        "val_nochange_mse": report.val_nochange_mse,
        "val_mse_per_dim": report.val_mse_per_dim,
        "data": f"{episodes} episodes of the context explorer (offroad_sim.driver.ManoeuvreDriver, "
        f"action noise N(0, {CONTEXT_NOISE_STD}))",
    }


def _evaluation_card(evaluation: dict[str, dict[str, Any]], episodes: int) -> dict[str, Any]:
    """The model card's account of its evaluation: `episodes` deterministic episodes per preset."""
    return {"episodes_per_terrain": episodes, "reset_seeds": f"0..{episodes - 1}", "deterministic": True,
            "results": evaluation}  # fmt: skip


def export_source(
    model_path: Path,
    terrain: str,
    out_dir: Path,
    seed: int = 0,
    force: bool = False,
    train_config: Path | None = None,
    friction: float | None = None,
    progress: bool = True,
    eval_episodes: int = CARD_EVAL_EPISODES,
    context_episodes: int = 60,
) -> Path:
    """Write `out_dir`/{model.zip, transition.pt, source.json, model_card.json}; returns `out_dir`.

    The card's evaluation runs `eval_episodes` per preset; the transition model is fitted on
    `context_episodes` episodes on `terrain`. The card's git commit is the training run's (from
    `train_config`, recorded when training started), else the one at the start of this export; its export
    git commit is always the latter (the transition model and the evaluation are made by this export)."""
    started = time.perf_counter()
    commit = git_commit()  # before this export writes into the repository (its own outputs would read as dirty)
    prepare_output_dir(out_dir, force)
    model = PPO.load(model_path, device="cpu")
    transition, report, n_samples = fit_context(terrain, friction, seed, episodes=context_episodes, progress=progress)
    save_source(Source(out_dir.name, model, transition), out_dir)
    evaluation = evaluate_on_presets(deterministic_action(model), episodes=eval_episodes, progress=progress)
    train_info = json.loads(train_config.read_text()) if train_config and train_config.is_file() else {}
    summary_file = model_path.parent / "summary.json"  # the training run's
    summary = json.loads(summary_file.read_text()) if summary_file.is_file() else {}
    card = {
        "name": out_dir.name,
        "algorithm": "PPO (stable-baselines3)",
        "terrain": terrain,
        "friction": friction if friction is not None else PRESETS[terrain].friction_range[0],
        "friction_range": [friction, friction] if friction is not None else list(PRESETS[terrain].friction_range),
        "train_command": train_info.get("command"),
        "seed": seed,
        "timesteps": int(model.num_timesteps),
        "train_wall_time_s": summary.get("wall_time_s"),
        "ppo": train_info.get("config", {}).get("ppo"),
        "train_resumes": len(train_info.get("resumes", [])),
        "observation": f"raw OffroadNav-v0 observation ({OBS_DIM}-d); no normalisation statistics",
        "terrain_encoder": _terrain_encoder_info(),
        "evaluation": _evaluation_card(evaluation, eval_episodes),
        "transition_model": _transition_model_card(report, n_samples, context_episodes),
        "versions": versions(),
        "git_commit": train_info.get("git_commit", commit),
        "export_git_commit": commit,
        "export_wall_time_s": round(time.perf_counter() - started, 1),
    }
    write_strict_json(out_dir / "model_card.json", card)
    success = ", ".join(f"{name} {result['success_rate']:.2f}" for name, result in evaluation.items())
    print(f"exported {out_dir}: success {success}; transition val mse {report.val_mse:.4g} (no-change baseline "
          f"{report.val_nochange_mse:.4g})")  # fmt: skip
    return out_dir
