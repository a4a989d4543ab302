"""The held-out adaptation command: bad input, and a tiny end-to-end run."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO

from carol import Source, fit_transition_model, save_source
from carol.similarity import REDUCTIONS as CAROL_REDUCTIONS
from offroad_sim.adaptation.config import REDUCTIONS
from offroad_sim.cli.adapt import main


def test_bad_input_exits_2_with_one_line(tiny_sources, tmp_path, refusal):
    sources = ["--sources", *map(str, tiny_sources)]
    for args, message in (
        (["--target", "moon", *sources], "invalid choice: 'moon'"),
        (["--sources", str(tmp_path / "missing")], "has no model.zip"),
        (["--iterations", "0", *sources], "--iterations: expected a positive integer, got '0'"),
        (["--episodes-per-iteration", "0", *sources], "expected a positive integer"),
        (["--temperature", "nan", *sources], "--temperature: expected a finite number > 0, got 'nan'"),
        (["--seeds", "1", "1", *sources], "--seeds repeats a seed: [1, 1]"),
        (
            ["--context-trials", "40", "--context-max-trials", "20", *sources],
            "--context-max-trials 20 is below --context-trials 40",
        ),
        (["--context-width", "1.5", *sources], "--context-width: expected a number in [0, 1], got '1.5'"),
        (["--resume", str(tmp_path / "nothing")], "no such folder"),
    ):
        assert message in refusal(main, args), args
    result = subprocess.run(
        [sys.executable, "-m", "offroad_sim.adapt", "--target", "moon"], capture_output=True, text=True
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr


def test_reduction_choices_are_carols():
    """The CLI's torch-free copy of eq. 3's reductions is carol's list."""
    assert REDUCTIONS == CAROL_REDUCTIONS


def test_sources_with_mismatched_spaces_are_rejected(tiny_sources, tmp_path, refusal):
    pendulum = PPO("MlpPolicy", gym.make("Pendulum-v1"), n_steps=64, device="cpu")
    data = (np.zeros((4, 3), np.float32), np.zeros((4, 1), np.float32), np.zeros((4, 3), np.float32))
    transition, _ = fit_transition_model(*data, epochs=1, val_fraction=0.0)
    odd = save_source(Source("pendulum", pendulum, transition), tmp_path / "pendulum")
    err = refusal(main, ["--sources", str(tiny_sources[0]), str(odd)])
    assert "pendulum" in err and "space" in err


def test_tiny_end_to_end_run(tiny_sources, tmp_path, refusal):
    out = tmp_path / "run"
    main(
        [
            "--sources",
            *map(str, tiny_sources),
            "--context-trials",
            "2",
            "--iterations",
            "1",
            "--episodes-per-iteration",
            "1",
            "--eval-episodes",
            "2",
            "--out",
            str(out),
            "--no-progress",
            "--rerun",
            str(tmp_path / "adapt.rrd"),
        ]
    )
    for name in ("config.json", "weights.json", "results.json", "episodes.csv", "summary.md", "curves.png"):
        assert (out / name).is_file(), name
    weights = json.loads((out / "weights.json").read_text())[0]["weights"]
    assert len(weights) == 2 and sum(weights) == pytest.approx(1.0)
    summary = json.loads((out / "results.json").read_text())[0]["summary"]
    assert set(summary) == {"SK concrete", "SK grass", "CARoL", "CARoL+", "PD", "LfS"}
    assert all(s["episodes"] == 2 for s in summary.values())
    target = PPO.load(out / "models" / "CARoL-seed0.zip")
    assert [
        layer.out_features for layer in target.policy.mlp_extractor.policy_net if hasattr(layer, "out_features")
    ] == [32, 32]
    assert "| CARoL |" in (out / "summary.md").read_text()
    from rerun.chunk import RrdReader

    entities = str(RrdReader(tmp_path / "adapt.rrd").store().summary())
    assert "/adaptation/weights" in entities and "/adaptation/table" in entities
    assert "--force" in refusal(main, ["--sources", *map(str, tiny_sources), "--out", str(out)])
