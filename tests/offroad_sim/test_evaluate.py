"""offroad_sim.evaluate and offroad_sim.view: arguments, output, determinism, recording."""

import json

import numpy as np
import pytest

from offroad_sim.cli.evaluate import main as evaluate_main
from offroad_sim.env import OffroadNavEnv
from offroad_sim.evaluation import load_policy
from offroad_sim.view import main as view_main
from runkit.errors import UsageError


def run_json(capsys, *args: str) -> dict:
    evaluate_main(["--no-progress", "--json", *args])
    return json.loads(capsys.readouterr().out)


def test_json_is_deterministic_and_uses_the_seed_offset(capsys):
    args = ("--policy", "scripted", "--terrain", "concrete", "--episodes", "1", "--seed-offset", "7")
    first, second = run_json(capsys, *args), run_json(capsys, *args)
    assert first == second
    assert [r["seed"] for r in first["results"]] == [7]
    for key in (
        "success_rate",
        "success_ci95",
        "roll_mean",
        "roll_std",
        "pitch_mean",
        "pitch_std",
        "time_mean",
        "time_std",
        "outcomes",
        "episodes",
    ):
        assert key in first


def test_table_and_friction_override(capsys):
    evaluate_main(
        [
            "--no-progress",
            "--policy",
            "scripted",
            "--terrain",
            "grass",
            "--episodes",
            "1",
            "--friction",
            "0.7",
        ]
    )
    out = capsys.readouterr().out
    for row in ("success rate", "|roll| deg", "|pitch| deg", "time to goal s", "0.70"):
        assert row in out


@pytest.mark.parametrize(
    "args, message",
    [
        (["--policy", "scripted", "--terrain", "mud"], "choose one of: concrete, grass, rock"),
        (["--policy", "no/such/policy", "--terrain", "rock"], "cannot read policy"),
        (["--policy", "scripted", "--terrain", "rock", "--episodes", "0"], "argument --episodes: expected a positive"),
        (["--policy", "scripted", "--terrain", "rock", "--episodes", "-3"], "argument --episodes: expected a positive"),
        (["--policy", "scripted", "--terrain", "rock", "--episodes", "nan"], "argument --episodes"),
        (["--policy", "scripted", "--terrain", "rock", "--friction", "3"], "--friction: expected a number in [0.05"),
        (["--policy", "scripted", "--terrain", "rock", "--friction", "nan"], "--friction"),
        (["--policy", "scripted", "--terrain", "rock", "--mesh-cell", "inf"], "--mesh-cell"),
        (["--policy", "scripted", "--terrain", "rock", "--rerun", "out.txt"], ".rrd"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, args, message):
    with pytest.raises(SystemExit) as exit_info:
        evaluate_main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize("main", [evaluate_main, view_main])
def test_existing_recording_is_kept_without_force(tmp_path, capsys, main):
    path = tmp_path / "old.rrd"
    path.write_bytes(b"precious")
    args = ["--no-progress", "--policy", "scripted", "--terrain", "grass", "--episodes", "1", "--rerun", str(path)]
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2 and "--force" in capsys.readouterr().err
    assert path.read_bytes() == b"precious"
    main([*args, "--force"])
    assert path.read_bytes() != b"precious"


def test_recording_into_a_file_or_missing_folder(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(SystemExit):
        evaluate_main(["--policy", "scripted", "--terrain", "rock", "--rerun", str(tmp_path / "notes.txt" / "a.rrd")])
    assert "is a file, not a folder" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_help_shows_defaults():
    from offroad_sim.cli.evaluate import build_parser

    text = build_parser().format_help()
    assert "(default: 20)" in text and "(default: 0.2)" in text


def test_policy_from_source_folder_or_zip(tmp_path):
    from stable_baselines3 import PPO

    env = OffroadNavEnv(terrain="grass")
    (tmp_path / "grass").mkdir()
    PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu").save(tmp_path / "grass" / "model.zip")
    obs, _ = env.reset(seed=0)
    for spec in (tmp_path / "grass", tmp_path / "grass" / "model.zip"):
        act = load_policy(str(spec), env)
        action = act(obs)
        assert action.shape == (2,) and np.array_equal(action, act(obs))  # deterministic


def test_policy_for_another_env_is_refused(tmp_path):
    import gymnasium
    from stable_baselines3 import PPO

    PPO("MlpPolicy", gymnasium.make("Pendulum-v1"), n_steps=64, batch_size=64, device="cpu").save(tmp_path / "p.zip")
    with pytest.raises(UsageError, match="expects a PPO policy for OffroadNav with observations"):
        load_policy(str(tmp_path / "p.zip"), OffroadNavEnv(terrain="grass"))


def test_rerun_flag_records_the_episodes(tmp_path, capsys):
    import rerun as rr

    path = tmp_path / "eval.rrd"
    data = run_json(capsys, "--policy", "scripted", "--terrain", "grass", "--episodes", "1", "--rerun", str(path))
    summary = rr.chunk.RrdReader(path).store().summary()
    assert "/episodes/seed0/vehicle" in summary and "/plots/pitch/seed0" in summary
    assert data["episodes"] == 1


def test_view_records_to_a_file(tmp_path, capsys):
    import rerun as rr

    path = tmp_path / "view.rrd"
    view_main(
        [
            "--no-progress",
            "--policy",
            "scripted",
            "--terrain",
            "rock",
            "--episodes",
            "1",
            "--rerun",
            str(path),
        ]
    )
    assert "seed 0:" in capsys.readouterr().out
    assert "/episodes/seed0/trajectory" in rr.chunk.RrdReader(path).store().summary()
