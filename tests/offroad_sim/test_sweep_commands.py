"""The off-road multi-run commands on runkit.sweep's local pool: `adapt` over pipeline seeds, `context weights`
over targets and context seeds, `train` over terrains, seeds and frictions. Two workers give the numbers of one
(the sequential run), a rerun skips the finished work, and bad flag combinations are one-line errors with exit
code 2 before any work. The backend flags: tests/test_sweep_backend_flags.py."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import torch
from stable_baselines3 import PPO

from offroad_sim.cli import adapt, context, train
from offroad_sim.training.config import TrainConfig

WALL_CLOCK = {"time_s", "timings", "wall_time_s", "compute_time_s", "time/fps", "time/time_elapsed"}


def _untimed(tree):
    """A JSON tree without its wall-clock entries."""
    if isinstance(tree, dict):
        return {k: _untimed(v) for k, v in tree.items() if k not in WALL_CLOCK}
    if isinstance(tree, list):
        return [_untimed(v) for v in tree]
    return tree


def _json(path: Path):
    return _untimed(json.loads(path.read_text()))


# ------------------------------------------------------------------------------------------------ adapt
@pytest.mark.slow
def test_adapt_seeds_on_two_workers_equal_one_worker_and_a_resume_keeps_finished_parts(tiny_sources, tmp_path):
    common = ["--sources", *map(str, tiny_sources), "--context-trials", "1", "--iterations", "1",
              "--episodes-per-iteration", "1", "--eval-episodes", "1", "--no-plus", "--seeds", "0", "1",
              "--no-progress"]  # fmt: skip
    adapt.main([*common, "--workers", "2", "--out", str(tmp_path / "pool")])
    adapt.main([*common, "--workers", "1", "--out", str(tmp_path / "sequential")])
    for name in ("weights.json", "results.json"):
        assert _json(tmp_path / "pool" / name) == _json(tmp_path / "sequential" / name), name
    assert (tmp_path / "pool" / "episodes.csv").read_text() == (tmp_path / "sequential" / "episodes.csv").read_text()
    parts = sorted((tmp_path / "pool" / "parts").rglob("*.json"))
    assert {p.parent.name for p in parts} == {"seed0", "seed1"}

    lost = tmp_path / "pool" / "parts" / "seed1" / "LfS.json"  # a unit whose worker was lost
    lost.unlink()
    stamps = {p: p.stat().st_mtime_ns for p in parts if p != lost}
    adapt.main(["--resume", str(tmp_path / "pool"), "--workers", "2", "--no-progress"])
    assert {p: p.stat().st_mtime_ns for p in parts if p != lost} == stamps  # finished parts are not redone
    assert lost.is_file()
    assert _json(tmp_path / "pool" / "results.json") == _json(tmp_path / "sequential" / "results.json")


def test_adapt_rerun_needs_this_process(tiny_sources, tmp_path, refusal):
    sources = ["--sources", *map(str, tiny_sources)]
    rrd = str(tmp_path / "adapt.rrd")
    err = refusal(adapt.main, [*sources, "--seeds", "0", "1", "--workers", "2", "--rerun", rrd])
    assert "--rerun records in this process: with several --seeds it needs --workers 1" in err
    err = refusal(adapt.main, [*sources, "--rerun", rrd, "--backend", "ray"])
    assert "--rerun records in this process: it needs --backend local" in err
    refusal(adapt.main, [*sources, "--workers", "0"])
    assert not any(tmp_path.iterdir())  # before any work


# ------------------------------------------------------------------------------------------------ context
@pytest.mark.slow
def test_context_weights_on_two_workers_equal_one_worker_in_the_same_order(tiny_sources, tmp_path, capsys, refusal):
    common = ["weights", "--sources", *map(str, tiny_sources), "--terrains", "grass", "rock", "--frictions", "0.4",
              "0.8", "--seeds", "0", "1", "--trials", "1"]  # fmt: skip
    tables = []
    for workers in ("2", "1"):
        context.main([*common, "--workers", workers, "--json", str(tmp_path / f"{workers}.json")])
        tables.append([line for line in capsys.readouterr().out.splitlines() if line.startswith("|")])
    assert tables[0] == tables[1] and len(tables[0]) == 2 + 8
    assert [line.split(" | ")[:3] for line in tables[0][2:4]] == [["| grass", "0.40", "0"], ["| grass", "0.40", "1"]]
    assert (tmp_path / "2.json").read_text() == (tmp_path / "1.json").read_text()
    refusal(context.main, [*common, "--workers", "0"])


# ------------------------------------------------------------------------------------------------ train
TRAIN = ["--terrain", "grass", "--seed", "0", "1", "--timesteps", "1024", "--eval-every", "1024",
         "--eval-episodes", "1", "--checkpoint-every", "1024", "--no-progress"]  # fmt: skip


def _same_model(a: Path, b: Path) -> bool:
    first, second = PPO.load(a, device="cpu"), PPO.load(b, device="cpu")
    x, y = first.policy.state_dict(), second.policy.state_dict()
    return (
        first.num_timesteps == second.num_timesteps and x.keys() == y.keys() and all(torch.equal(x[k], y[k]) for k in x)
    )


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path) as handle:
        return [{k: v for k, v in row.items() if k not in WALL_CLOCK} for row in csv.DictReader(handle)]


@pytest.mark.slow
def test_train_sweep_on_two_workers_equals_one_worker_and_a_rerun_skips_or_resumes(tmp_path, capsys):
    train.main([*TRAIN, "--workers", "2", "--out", str(tmp_path / "pool")])
    train.main([*TRAIN, "--workers", "1", "--out", str(tmp_path / "sequential")])
    runs = ("grass-seed0", "grass-seed1")
    for run in runs:
        pool, sequential = tmp_path / "pool" / run, tmp_path / "sequential" / run
        assert _same_model(pool / "final_model.zip", sequential / "final_model.zip"), run
        for name in ("eval.csv", "progress.csv"):
            assert _rows(pool / name) == _rows(sequential / name), (run, name)
        assert json.loads((pool / "config.json").read_text())["config"]["n_envs"] == 1
    capsys.readouterr()

    files = sorted(p for p in (tmp_path / "pool").rglob("*") if p.is_file())
    stamps = {p: p.stat().st_mtime_ns for p in files}
    train.main([*TRAIN, "--workers", "2", "--out", str(tmp_path / "pool")])
    assert "0 runs to train, 2 finished runs skipped" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in files} == stamps

    lost = tmp_path / "pool" / "grass-seed1"  # its worker was lost after the checkpoint, before the final model
    for name in ("final_model.zip", "summary.json"):
        (lost / name).unlink()
    train.main([*TRAIN, "--workers", "2", "--out", str(tmp_path / "pool")])
    assert "1 runs to train, 1 finished runs skipped" in capsys.readouterr().out
    assert len(json.loads((lost / "config.json").read_text())["resumes"]) == 1  # continued, not started anew
    assert _same_model(lost / "final_model.zip", tmp_path / "sequential" / "grass-seed1" / "final_model.zip")
    assert (tmp_path / "pool" / "grass-seed0" / "final_model.zip").stat().st_mtime_ns == stamps[
        tmp_path / "pool" / "grass-seed0" / "final_model.zip"
    ]


def test_train_sweep_folders_and_bad_flag_combinations(tmp_path, refusal, monkeypatch):
    from runkit import sweep

    planned = []
    monkeypatch.setattr(sweep, "run_tasks", lambda function, items, *args, **kwargs: planned.extend(items))
    train.main(["--terrain", "grass", "rock", "--seed", "3", "--friction", "0.5", "0.7", "--out", str(tmp_path)])
    assert [out.name for _, out, _, _ in planned] == ["grass-f0.5-seed3", "grass-f0.7-seed3", "rock-f0.5-seed3",
                                                     "rock-f0.7-seed3"]  # fmt: skip
    assert planned[0][0][:4] == ["--terrain", "grass", "--seed", "3"] and "--n-envs" in planned[0][0]
    assert planned[0][0][planned[0][0].index("--n-envs") + 1] == "1"  # a sweep's runs: one env process each
    assert planned[0][0][planned[0][0].index("--batch-size") + 1] == "512"  # the recipe's minibatch, explicit
    assert not any(tmp_path.iterdir())  # the stand-in runner trained nothing

    sweep_args = ["--terrain", "grass", "--seed", "0", "1", "--out", str(tmp_path)]
    for flags, message in (
        (["--resume", str(tmp_path)], "--resume takes one run, not a sweep"),
        (["--export", str(tmp_path / "x")], "--export takes one run, not a sweep"),
        (["--rerun", str(tmp_path / "x.rrd")], "--rerun takes one run, not a sweep"),
        (["--force"], "--force takes one run"),
        (["--friction", "0.5", "0.5"], "--friction repeats a value: [0.5, 0.5]"),
        (["--workers", "0"], "--workers: expected a positive integer, got '0'"),
    ):
        assert message in refusal(train.main, [*sweep_args, *flags]), flags
    assert "--terrain is required" in refusal(train.main, ["--seed", "0", "1"])
    (tmp_path / "grass-seed1").mkdir()
    (tmp_path / "grass-seed1" / "notes.txt").write_text("keep")
    assert "not a run folder (no config.json)" in refusal(train.main, sweep_args)
    recorded = TrainConfig(terrain="grass", seed=1, n_envs=1, eval_every=5)
    (tmp_path / "grass-seed1" / "config.json").write_text(json.dumps({"config": recorded.to_dict()}))
    assert "--eval-every 25000 differs from the run's 5" in refusal(train.main, [*sweep_args, "--eval-every", "25000"])
    assert "--batch-size 256 differs from the run's 512" in refusal(train.main, [*sweep_args, "--batch-size", "256"])
    assert "--batch-size 2000 must lie in [2, 1024]" in refusal(train.main, [*sweep_args, "--batch-size", "2000"])
    assert (tmp_path / "grass-seed1" / "notes.txt").read_text() == "keep"
