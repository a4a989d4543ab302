"""experiments.carracing: tasks, weights units and their resume, source checkpoints, and CLI refusals."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

from experiments.carracing import context  # noqa: E402
from experiments.carracing.env import FEATURE_NAMES  # noqa: E402
from experiments.carracing.settings import SOURCE_PPO, SPEED_GYRO_DIMS, SourceSettings  # noqa: E402
from experiments.carracing.tasks import PAPER_WEIGHTS, SOURCE_TASKS, TARGET_TASKS, target_friction, target_name  # noqa: E402

REPO_DIR = Path(__file__).resolve().parents[3]


@pytest.fixture
def carracing_main(monkeypatch):
    from experiments.carracing.__main__ import main

    monkeypatch.chdir(REPO_DIR)
    return main


@pytest.fixture
def refused(refusal, carracing_main):
    """`refused(*args)`: the one-line error (exit 2) of `python -m experiments.carracing ARGS`."""
    return lambda *args: refusal(carracing_main, [str(a) for a in args])


@pytest.fixture(scope="module")
def tiny_sources(tmp_path_factory) -> Path:
    """Transition models of T1..T3 fitted on little data (no policies)."""
    root = tmp_path_factory.mktemp("sources")
    for name in SOURCE_TASKS:
        context.fit_and_save_transition(name, root / name, steps=800, epochs=3, seed=0)
    return root


#: PPO with tiny rollouts and one epoch: a source trains in seconds.
TINY_PPO = dataclasses.replace(SOURCE_PPO, n_steps=64, batch_size=64, n_epochs=1)


def test_task_grid_matches_the_paper():
    assert SOURCE_TASKS == {"T1": 0.5, "T2": 1.0, "T3": 2.0}
    assert list(TARGET_TASKS.values()) == [0.2, 0.5, 0.7, 1.0, 1.3, 1.7, 2.0, 2.3]
    for row in PAPER_WEIGHTS.values():
        assert sum(row) == pytest.approx(1.0, abs=0.011)


def test_speed_and_gyroscope_dims_name_those_features():
    assert [FEATURE_NAMES[i] for i in SPEED_GYRO_DIMS] == ["speed", "gyroscope"]


def test_targets_are_named_or_written_out():
    assert target_friction("c") == 0.7 and target_friction("0.35") == 0.35
    assert target_name("0.350") == "0.35" and target_name("h") == "h"
    for bad in ("z", "0", "-1", "nan", "inf"):
        with pytest.raises(ValueError):
            target_friction(bad)


def test_distance_spearman_known_answers():
    assert context.distance_spearman(0.2, np.array([0.9, 0.08, 0.02])) == -1.0  # nearest source heaviest
    assert context.distance_spearman(0.2, np.array([0.02, 0.08, 0.9])) == 1.0
    assert context.distance_spearman(1.0, np.array([1 / 3] * 3)) is None


def test_context_seeds_are_distinct_and_subset_independent():
    seeds = {context.context_seed(t, s) for t in [*TARGET_TASKS, "0.35"] for s in range(10)}
    assert len(seeds) == 90


def test_weights_units_are_written_once_and_kept(tiny_sources, tmp_path):
    models = context.load_transition_models(tiny_sources)
    digests = context.model_digests(tiny_sources)
    study = context.WeightsStudy(context_steps=300, seeds=[0, 1], temperature=0.05, reduction="huber")
    record = context.weights_record(models, ["a", "0.35"], study, tmp_path, digests, force=False)
    row = record["targets"]["a"]
    assert row["friction"] == 0.2 and len(row["weights"]) == 2
    for weights in row["weights"]:
        assert sum(weights) == pytest.approx(1.0) and all(w >= 0 for w in weights)
    assert np.allclose(row["mean"], np.mean(row["weights"], axis=0))
    assert record["targets"]["0.35"]["paper_weights"] is None and record["argmax_judged"] == 1
    unit = tmp_path / "units" / "a.json"
    before = unit.stat().st_mtime_ns
    again = context.weights_record(models, ["a", "0.35"], study, tmp_path, digests, force=False)
    assert unit.stat().st_mtime_ns == before and again["targets"] == record["targets"]  # kept, not recomputed
    other = context.WeightsStudy(context_steps=300, seeds=[0], temperature=0.05, reduction="huber")
    with pytest.raises(Exception, match="other settings"):
        context.weights_record(models, ["a"], other, tmp_path, digests, force=False)
    assert unit.stat().st_mtime_ns == before


def test_weights_are_seeded(tiny_sources, tmp_path):
    models = context.load_transition_models(tiny_sources)
    study = context.WeightsStudy(context_steps=300, seeds=[3], temperature=0.05, reduction="huber")
    a = context.target_unit("e", models, study)
    b = context.target_unit("e", models, study)
    assert a == b


def test_a_stopped_source_training_resumes_from_its_checkpoint(tmp_path):
    from experiments.carracing.sources import build_model, train_source
    from experiments.lunarlander import checkpoints

    settings = SourceSettings(timesteps=512, n_envs=2, ppo=TINY_PPO, checkpoint_every=256,
                              eval_episodes=1, transition_steps=400, transition_epochs=2)  # fmt: skip
    folder = checkpoints.checkpoint_folder(tmp_path)
    model = build_model(settings, 1.0)
    model.learn(256, callback=checkpoints.CheckpointEvery(folder, settings, settings.checkpoint_every))
    assert checkpoints.read_state(folder)["steps"] == 256 and checkpoints.read_state(folder)["buffer"] is None
    card = train_source("T2", 1.0, settings, tmp_path)
    assert card["resumed_from_steps"] == 256 and card["final_steps"] == 512
    assert len(card["own_task_episode_returns_sampled"]) == card["own_task_return_sampled"]["episodes"] == 1
    assert checkpoints.read_state(folder)["steps"] == 512  # the final state stays, to continue from
    assert (tmp_path / "model.zip").is_file() and (tmp_path / "transition.pt").is_file()


def test_sources_keeps_finished_ones_and_continues_a_longer_run(tmp_path, run_main, carracing_main, monkeypatch):
    from experiments.carracing import commands
    from experiments.lunarlander import checkpoints

    tiny = SourceSettings(timesteps=256, n_envs=2, ppo=TINY_PPO, checkpoint_every=128,
                          eval_episodes=1, transition_steps=300, transition_epochs=1)  # fmt: skip
    commands.train_sources(["T1"], tiny, tmp_path, force=False, jobs=1)
    card = (tmp_path / "T1" / "model_card.json").read_bytes()
    commands.train_sources(["T1"], tiny, tmp_path, force=False, jobs=1)  # finished: kept as it is
    assert (tmp_path / "T1" / "model_card.json").read_bytes() == card
    longer = dataclasses.replace(tiny, timesteps=384)
    commands.train_sources(["T1"], longer, tmp_path, force=False, jobs=1)
    body = json.loads((tmp_path / "T1" / "model_card.json").read_text())
    assert body["resumed_from_steps"] == 256 and body["final_steps"] == 384
    assert checkpoints.read_state(checkpoints.checkpoint_folder(tmp_path / "T1"))["steps"] == 384


# ---------------------------------------------------------------------------------------------- refusals
@pytest.mark.parametrize("target", ["T4", "a"])
def test_sources_refuses_an_unknown_source_task(refused, target):
    assert "--target" in refused("sources", "--target", target)


@pytest.mark.parametrize("target", ["zz", "0", "-1", "nan", "inf", "-inf"])
def test_weights_refuses_an_unknown_target_or_a_bad_friction(refused, target, tiny_sources, tmp_path):
    assert "--targets" in refused("weights", "--sources", tiny_sources, "--out", tmp_path / "o", "--targets", target)
    assert not (tmp_path / "o").exists()


def test_weights_refuses_a_missing_source_folder(refused, tmp_path):
    assert "no such folder" in refused("weights", "--sources", tmp_path / "none", "--out", tmp_path / "o")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no transition model" in refused("weights", "--sources", empty, "--out", tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_weights_refuses_units_made_otherwise_without_force(refused, tiny_sources, tmp_path, run_main,
                                                             carracing_main):  # fmt: skip
    out = tmp_path / "o"
    args = ["weights", "--sources", str(tiny_sources), "--out", str(out), "--targets", "b", "--context-steps", "200",
            "--context-seeds", "1"]  # fmt: skip
    assert run_main(carracing_main, args).code == 0
    written = (out / "units" / "b.json").read_bytes()
    assert json.loads((out / "weights.json").read_text())["targets"]["b"]["friction"] == 0.5
    assert "--force" in refused(*args[:-1], "2")
    assert (out / "units" / "b.json").read_bytes() == written


def test_sources_refuses_to_overwrite_a_trained_source(refused, tmp_path):
    folder = tmp_path / "T1"
    folder.mkdir()
    (folder / "model_card.json").write_text("{}")
    assert "--force" in refused("sources", "--target", "T1", "--out", tmp_path, "--timesteps", "8")
    assert (folder / "model_card.json").read_text() == "{}"


def test_transitions_refuses_to_overwrite_a_model(refused, tiny_sources):
    before = (tiny_sources / "T1" / "transition.pt").read_bytes()
    assert "--force" in refused("transitions", "--sources", tiny_sources, "--target", "T1")
    assert (tiny_sources / "T1" / "transition.pt").read_bytes() == before


def test_throughput_refuses_an_existing_json(refused, tmp_path):
    path = tmp_path / "t.json"
    path.write_text("{}")
    assert "--force" in refused("throughput", "--json", path)
    assert path.read_text() == "{}"


@pytest.mark.parametrize("bad", ["0", "-3", "x"])
def test_numbers_are_checked(refused, bad):
    assert "--timesteps" in refused("sources", "--timesteps", bad)


def test_help_lists_the_subcommands(run_main, carracing_main):
    code, out, _ = run_main(carracing_main, ["--help"])
    assert code == 0
    for command in ("sources", "transitions", "weights", "throughput", "sk", "report", "all"):
        assert command in out


@pytest.mark.slow
def test_make_carracing_quick_runs_the_pipeline(tmp_path):
    import subprocess

    out = tmp_path / "quick"
    done = subprocess.run(["make", "carracing-quick", f"CARRACING_QUICK_OUT={out}"], cwd=REPO_DIR,
                          capture_output=True, text=True, timeout=900)  # fmt: skip
    assert done.returncode == 0, done.stderr
    record = json.loads((out / "weights.json").read_text())
    assert list(record["targets"]) == list(TARGET_TASKS)
    assert all(math.isclose(sum(r["mean"]), 1.0, abs_tol=1e-6) for r in record["targets"].values())
    for name in SOURCE_TASKS:
        assert (out / "sources" / name / "model_card.json").is_file()


def test_sk_refuses_missing_sources_and_bad_targets(refused, tiny_sources, tmp_path):
    assert "no trained source T1" in refused("sk", "--sources", tiny_sources)  # transition models, no policies
    assert "no such folder" in refused("sk", "--sources", tmp_path / "none")
    assert "--targets" in refused("sk", "--sources", tiny_sources, "--targets", "0")
