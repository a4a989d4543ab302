"""Fault tests: SIGKILL, SIGINT and SIGTERM during `train` and during `adapt`, then --resume.

Each resumed run must end where an uninterrupted run with the same seed ends (same model parameters and
optimizer state, the same log rows and results), every log row and result part written before the signal
must still be there, and no worker process may outlive a killed parent.

SIGINT runs with the slow tests (`make test-all`): the stop handler (runkit.interrupts.StopSignals) treats it
exactly as SIGTERM, which the default run covers, and the two cost about a minute together.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from stable_baselines3 import PPO

from offroad_sim.cli import adapt, train
from offroad_sim.constants import REPO_DIR

SIGNALS = (
    pytest.param(signal.SIGKILL, marks=pytest.mark.slow),
    pytest.param(signal.SIGINT, marks=pytest.mark.slow),
    signal.SIGTERM,
)
"""SIGTERM in the default run; SIGKILL and SIGINT (the same resume from the last checkpoint) with the slow tests."""
WALL_CLOCK_COLUMNS = {"time/fps", "time/time_elapsed"}


def _start(module: str, *args: str) -> subprocess.Popen:
    """The CLI in its own process group, as a terminal would run it."""
    return subprocess.Popen(
        [sys.executable, "-m", module, *args],
        cwd=REPO_DIR,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )


def _run(module: str, *args: str) -> str:
    proc = _start(module, *args)
    output, _ = proc.communicate(timeout=400)
    assert proc.returncode == 0, output
    return output


def _wait_for(condition, proc: subprocess.Popen, timeout: float = 240) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, proc.communicate()[0]
        assert time.monotonic() < deadline, "timed out waiting for the run to get going"
        time.sleep(0.2)


def _descendants(pid: int) -> set[int]:
    """Every live process below `pid` (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _interrupt(proc: subprocess.Popen, sig: signal.Signals) -> str:
    """Send `sig` as a terminal or a process manager would (SIGKILL to the main process only, which must take
    its workers with it; SIGINT / SIGTERM to the process group); returns the output."""
    workers = _descendants(proc.pid)
    if sig == signal.SIGKILL:
        proc.kill()
    else:
        os.killpg(proc.pid, sig)
    output, _ = proc.communicate(timeout=240)
    expected = -signal.SIGKILL if sig == signal.SIGKILL else 128 + sig
    assert proc.returncode == expected, output
    deadline = time.monotonic() + 15
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [p for p in workers if _alive(p)], "worker processes outlived their parent"
    if sig != signal.SIGKILL:
        assert "Traceback" not in output and "resume with" in output, output
    return output


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path) as handle:
        return [{k: v for k, v in row.items() if k not in WALL_CLOCK_COLUMNS} for row in csv.DictReader(handle)]


# ------------------------------------------------------------------------------------------------ train
TRAIN = ["--terrain", "grass", "--n-envs", "2", "--timesteps", "6144", "--checkpoint-every", "2048",
         "--eval-every", "2048", "--eval-episodes", "1", "--no-progress"]  # fmt: skip


@pytest.fixture(scope="module")
def uninterrupted_train(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("train") / "run"
    _run("offroad_sim.train", *TRAIN, "--out", str(out))
    return out


def _same_learner(a: Path, b: Path) -> None:
    first, second = PPO.load(a, device="cpu"), PPO.load(b, device="cpu")
    assert first.num_timesteps == second.num_timesteps
    for x, y in ((first.policy, second.policy), (first.policy.optimizer, second.policy.optimizer)):
        flat_x, flat_y = _flatten(x.state_dict()), _flatten(y.state_dict())
        assert flat_x.keys() == flat_y.keys()
        for key, value in flat_x.items():
            same = torch.equal(value, flat_y[key]) if isinstance(value, torch.Tensor) else value == flat_y[key]
            assert same, key


def _flatten(tree, prefix: str = "") -> dict:
    if isinstance(tree, dict):
        return {k: v for key, sub in tree.items() for k, v in _flatten(sub, f"{prefix}{key}/").items()}
    if isinstance(tree, list | tuple):
        return {k: v for i, sub in enumerate(tree) for k, v in _flatten(sub, f"{prefix}{i}/").items()}
    return {prefix: tree}


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_train_resumes_to_the_uninterrupted_result(uninterrupted_train, tmp_path, refusal, sig):
    out = tmp_path / "run"
    proc = _start("offroad_sim.train", *TRAIN, "--out", str(out))
    _wait_for(lambda: (out / "checkpoints" / "latest.zip").is_file(), proc)
    output = _interrupt(proc, sig)
    before = {name: _rows(out / name) for name in ("progress.csv", "eval.csv")}
    if sig != signal.SIGKILL:
        assert f"--resume {out}" in output

    err = refusal(train.main, [*TRAIN, "--out", str(out)])
    assert "--resume" in err and "--force" in err

    _run("offroad_sim.train", "--resume", str(out), "--no-progress")
    _same_learner(uninterrupted_train / "final_model.zip", out / "final_model.zip")
    for name, rows in before.items():
        final = _rows(out / name)
        assert final == _rows(uninterrupted_train / name), name
        kept = [any(all(f.get(k) == v for k, v in row.items()) for f in final) for row in rows]
        assert all(kept), f"a row of {name} written before the signal is gone"  # (later rows add columns)
    config = json.loads((out / "config.json").read_text())
    assert config["config"]["terrain"] == "grass" and len(config["resumes"]) == 1


def test_resume_refuses_other_settings_and_a_finished_run_is_left_alone(uninterrupted_train, refusal):
    err = refusal(train.main, ["--resume", str(uninterrupted_train), "--terrain", "concrete"])
    assert "--terrain concrete differs from the run's grass" in err
    digest = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in uninterrupted_train.rglob("*") if p.is_file()}
    result = subprocess.run([sys.executable, "-m", "offroad_sim.train", "--resume", str(uninterrupted_train)],
                            capture_output=True, text=True, cwd=REPO_DIR)  # fmt: skip
    assert result.returncode == 0 and "is complete at 6144 steps" in result.stdout
    assert digest == {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in uninterrupted_train.rglob("*")
                      if p.is_file()}  # fmt: skip


# ------------------------------------------------------------------------------------------------ adapt
def _adapt_args(sources: list[Path]) -> list[str]:
    return ["--sources", *map(str, sources), "--context-trials", "2", "--iterations", "1",
            "--episodes-per-iteration", "1", "--eval-episodes", "2", "--seeds", "0", "1", "--no-progress"]  # fmt: skip


@pytest.fixture(scope="module")
def uninterrupted_adapt(tiny_sources, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("adapt") / "run"
    _run("offroad_sim.adapt", *_adapt_args(tiny_sources), "--out", str(out))
    return out


def _results(out: Path) -> tuple:
    results = json.loads((out / "results.json").read_text())
    return (
        json.loads((out / "weights.json").read_text()),
        [{k: v for k, v in r.items() if k != "timings"} for r in results[:-1]],
        (out / "episodes.csv").read_text(),
    )


def _parts(out: Path) -> dict[str, str]:
    """Every result part, without its timing."""
    found = {}
    for path in sorted((out / "parts").rglob("*.json")):
        part = json.loads(path.read_text())
        part.pop("time_s")
        found[str(path.relative_to(out))] = json.dumps(part, sort_keys=True)
    return found


@pytest.mark.slow  # the train resume keeps SIGTERM in the default run
@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: s.name)
def test_adapt_resumes_to_the_uninterrupted_result(tiny_sources, uninterrupted_adapt, tmp_path, refusal, sig):
    out = tmp_path / "run"
    proc = _start("offroad_sim.adapt", *_adapt_args(tiny_sources), "--out", str(out))
    _wait_for(lambda: (out / "parts" / "seed0" / "SK_grass.json").is_file(), proc)
    _interrupt(proc, sig)
    before = _parts(out)
    assert before and not (out / "results.json").exists()

    err = refusal(adapt.main, [*_adapt_args(tiny_sources), "--out", str(out)])
    assert "--resume" in err

    _run("offroad_sim.adapt", "--resume", str(out), "--no-progress")
    assert _results(out) == _results(uninterrupted_adapt)
    after = _parts(out)
    assert after == _parts(uninterrupted_adapt)
    assert all(after[name] == part for name, part in before.items())
