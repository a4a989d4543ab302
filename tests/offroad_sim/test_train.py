"""The training command: bad input, a 2,048-step smoke run, resume, and export (signals: test_faults.py)."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest
from stable_baselines3 import PPO

from offroad_sim.cli.train import main
from offroad_sim.observation import OBS_DIM
from offroad_sim.sources.context_data import CONTEXT_TARGET_DIMS
from terrains import CARD_PRESETS, PRESETS


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "offroad_sim.train", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--terrain", "lava"], f"invalid choice: 'lava' (choose from {', '.join(map(repr, PRESETS))})"),
        (["--terrain", "grass", "--timesteps", "0"], "--timesteps: expected a positive integer, got '0'"),
        (["--terrain", "grass", "--resume", "does/not/exist.zip"], "--resume does/not/exist.zip: no such folder"),
        (["--terrain", "grass", "--friction", "5"], "--friction: expected a number in [0.05, 2], got '5'"),
        (["--timesteps", "10"], "--terrain is required (or --resume RUN to continue a run)"),
        (
            ["--terrain", "grass", "--n-envs", "1", "--batch-size", "2000"],
            "--batch-size 2000 must lie in [2, 1024] (n_steps 1024 x 1 env processes per PPO iteration)",
        ),
        (["--terrain", "grass", "--n-envs", "2", "--batch-size", "1"], "--batch-size 1 must lie in [2, 2048]"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(args, message):
    result = _cli(*args)
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_the_default_minibatch_is_half_the_rollout_at_most_1024_and_a_given_or_recorded_one_is_kept():
    from offroad_sim.training.config import PPOConfig, TrainConfig, default_minibatch

    assert [TrainConfig(terrain="grass", n_envs=n).ppo.batch_size for n in (1, 2, 3, 8)] == [512, 1024, 1024, 1024]
    assert default_minibatch(256, 1) == 128 and default_minibatch(256, 4) == 512  # half an iteration's samples
    assert default_minibatch(2, 1) == 2  # never below SB3's smallest minibatch
    assert TrainConfig(terrain="grass", n_envs=2, ppo=PPOConfig(batch_size=256)).ppo.batch_size == 256
    # a run recorded before the rule (512 at two envs) resumes with its own minibatch
    old = TrainConfig(terrain="grass", n_envs=2, ppo=PPOConfig(batch_size=512)).to_dict()
    assert TrainConfig.from_dict(old).ppo.batch_size == 512 and TrainConfig.from_dict(old).to_dict() == old
    assert PPOConfig().batch_size is None  # resolved only where n_envs is known


def test_existing_output_folder_is_refused_without_force(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "keep.txt").write_text("precious")
    result = _cli("--terrain", "grass", "--out", str(tmp_path / "run"))
    assert result.returncode == 2 and "--force" in result.stderr
    assert (tmp_path / "run" / "keep.txt").read_text() == "precious"


def test_smoke_run_resume_and_export(tmp_path):
    run = tmp_path / "run"
    common = [
        "--terrain",
        "grass",
        "--n-envs",
        "1",
        "--eval-every",
        "1024",
        "--eval-episodes",
        "1",
        "--checkpoint-every",
        "1024",
        "--no-progress",
    ]
    rerun = str(tmp_path / "train.rrd")
    main([*common, "--timesteps", "2048", "--batch-size", "256", "--out", str(run), "--rerun", rerun])
    for name in (
        "config.json",
        "progress.csv",
        "eval.csv",
        "final_model.zip",
        "checkpoints/latest.zip",
        "summary.json",
    ):
        assert (run / name).is_file(), name
    config = json.loads((run / "config.json").read_text())
    assert config["config"]["seed"] == 0 and "mujoco" in config["versions"] and config["git_commit"]
    assert config["config"]["ppo"]["batch_size"] == 256 and PPO.load(run / "final_model.zip").batch_size == 256
    assert json.loads((run / "summary.json").read_text())["timesteps"] == 2048
    first_rows = len(list(csv.DictReader(open(run / "eval.csv"))))
    from rerun.chunk import RrdReader

    entities = str(RrdReader(tmp_path / "train.rrd").store().summary())
    assert "/adaptation/metrics" in entities and "vehicle" in entities  # eval rows and a recorded episode

    main([*common, "--timesteps", "3072", "--resume", str(run / "checkpoints" / "latest.zip")])
    resumed = PPO.load(run / "final_model.zip")
    assert resumed.num_timesteps == 3072  # the step count carried on
    assert len(list(csv.DictReader(open(run / "eval.csv")))) > first_rows  # the log was appended, not reset

    from offroad_sim.sources.export import export_source

    out = export_source(
        run / "final_model.zip",
        "grass",
        tmp_path / "grass",
        eval_episodes=1,
        context_episodes=2,
        progress=False,
        train_config=run / "config.json",
    )
    card = json.loads((out / "model_card.json").read_text())
    assert set(card["evaluation"]["results"]) == set(CARD_PRESETS)
    assert card["timesteps"] == 3072 and card["transition_model"]["val_mse"] is not None
    assert card["train_command"].startswith("python -m offroad_sim.train")
    from carol import load_source

    source = load_source(out)
    obs = np.zeros((1, OBS_DIM), dtype=np.float32)
    assert source.transition_model.predict(obs, np.zeros((1, 2), np.float32)).shape == (1, len(CONTEXT_TARGET_DIMS))
    assert PPO.load(out / "model.zip").predict(obs[0], deterministic=True)[0].shape == (2,)


def _sigterm_is_default_after_building_one_env(results) -> None:
    import signal

    from offroad_sim.training.vec_env import make_vec_env

    venv = make_vec_env("grass", 1, 0)
    results.put(signal.getsignal(signal.SIGTERM) == signal.SIG_DFL)
    venv.close()


def test_a_single_env_keeps_the_signal_handling_of_the_process_it_runs_in():
    """Only SubprocVecEnv workers ignore stop signals: an in-process env built in any child process (a sweep's
    pool worker) must leave that process stoppable."""
    import multiprocessing

    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    child = context.Process(target=_sigterm_is_default_after_building_one_env, args=(results,))
    child.start()
    assert results.get(timeout=120) is True
    child.join(30)
