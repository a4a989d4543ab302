"""carol.datasets and `python -m carol weights`: .npz and Minari datasets read into checked Transitions, the
weights with their data report, and every bad input a one-line error naming the field (exit 2, nothing written).
The LunarLander sources (policies/lunarlander/td3) stand in for any task: carol needs no simulator."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import carol
from carol.cli import main
from carol.datasets import DatasetError, npz_transitions

ROOT = Path(__file__).resolve().parents[2]
SOURCES = [ROOT / "policies" / "lunarlander" / "td3" / name for name in ("T1", "T2")]
LANDER_SPACE_HIGH = np.array([2.5, 2.5, 10, 10, 6.2831855, 10, 1, 1], np.float32)


def lander_arrays(n_episodes: int = 4, steps: int = 30, seed: int = 0) -> dict[str, np.ndarray]:
    """Flat-layout arrays of plausible in-range lander transitions (smooth random walks)."""
    rng = np.random.default_rng(seed)
    obs, nxt, actions = [], [], []
    for _ in range(n_episodes):
        s = rng.uniform(-0.3, 0.3, 8).astype(np.float32)
        s[6:] = 0.0
        for _ in range(steps):
            a = rng.uniform(-1, 1, 2).astype(np.float32)
            s2 = s.copy()
            s2[:6] += rng.normal(0, 0.02, 6).astype(np.float32)
            obs.append(s), actions.append(a), nxt.append(s2)
            s = s2
    lengths = np.full(n_episodes, steps, np.int64)
    return {"obs": np.stack(obs), "actions": np.stack(actions), "next_obs": np.stack(nxt), "episode_lengths": lengths}


def run_cli(tmp_path: Path, arrays: dict[str, np.ndarray], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """`python -m carol weights` (in process) on `arrays` saved as a .npz; (exit code, stderr)."""
    data = tmp_path / "data.npz"
    np.savez(data, **arrays)
    out = tmp_path / "weights.json"
    argv = ["weights", "--sources", *map(str, SOURCES), "--dataset", str(data), "--json", str(out)]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    return int(exit_info.value.code or 0), capsys.readouterr().err


def test_flat_and_per_episode_npz_give_the_same_transitions(tmp_path: Path) -> None:
    flat = lander_arrays()
    np.savez(tmp_path / "flat.npz", **flat)
    lengths = flat["episode_lengths"]
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    episodes = [np.concatenate([flat["obs"][s : s + k], flat["next_obs"][s + k - 1 : s + k]]) for s, k in
                zip(starts, lengths, strict=True)]  # fmt: skip
    np.savez(tmp_path / "episodes.npz", observations=np.concatenate(episodes), actions=flat["actions"],
             episode_lengths=lengths)  # fmt: skip
    a, b = npz_transitions(tmp_path / "flat.npz"), npz_transitions(tmp_path / "episodes.npz")
    for field in ("obs", "actions", "next_obs"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert a.episode_lengths == b.episode_lengths == tuple(lengths)


def test_flat_npz_without_lengths_is_one_episode(tmp_path: Path) -> None:
    arrays = lander_arrays()
    del arrays["episode_lengths"]
    np.savez(tmp_path / "d.npz", **arrays)
    assert npz_transitions(tmp_path / "d.npz").episode_lengths == (len(arrays["obs"]),)


def test_weights_json_matches_the_library_and_reads_back(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    arrays = lander_arrays()
    np.savez(tmp_path / "data.npz", **arrays)
    out = tmp_path / "w.json"
    main(["weights", "--sources", *map(str, SOURCES), "--dataset", str(tmp_path / "data.npz"), "--json", str(out)])
    report = json.loads(out.read_text())
    models = [carol.load_source(s).transition_model for s in SOURCES]
    data = carol.Transitions(arrays["obs"], arrays["actions"], arrays["next_obs"])
    expected = carol.context_weights(models, data, reduction="huber", temperature=0.1)
    np.testing.assert_allclose(report["weights"], expected, rtol=0, atol=1e-12)
    assert report["data"]["transitions"] == 120 and report["data"]["episodes"] == 4
    assert all(0 <= share <= 1 for share in report["data"]["outside"].values())
    np.testing.assert_allclose(carol.read_weights(out, ["T2", "T1"]), expected[::-1], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="sources"):
        carol.read_weights(out, ["T1", "T3"])


@pytest.mark.parametrize(
    ("spoil", "field"),
    [
        (lambda a: {k: v[:20] if k != "episode_lengths" else np.array([20]) for k, v in a.items()}, "transitions"),
        (lambda a: {**a, "obs": np.where(np.arange(len(a["obs"]))[:, None] == 7, np.nan, a["obs"])}, "obs"),
        (lambda a: {**a, "obs": a["obs"][:, :6], "next_obs": a["next_obs"][:, :6]}, "obs"),
        (lambda a: {**a, "actions": a["actions"] * 1.5}, "actions"),
    ],
    ids=["too-few-transitions", "nan-rows", "layout", "actions-out-of-bounds"],
)
def test_bad_input_is_one_line_naming_the_field_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], spoil, field: str
) -> None:
    code, err = run_cli(tmp_path, spoil(lander_arrays()), capsys)
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert f": {field}:" in err
    assert not (tmp_path / "weights.json").exists()


def test_declared_layout_must_match_the_sources() -> None:
    space = carol.load_source(SOURCES[0]).observation_space
    arrays = lander_arrays()
    t = carol.Transitions(arrays["obs"], arrays["actions"], arrays["next_obs"], episode_lengths=(120,))
    import gymnasium as gym

    other = gym.spaces.Box(-LANDER_SPACE_HIGH * 2, LANDER_SPACE_HIGH * 2, dtype=np.float32)
    with pytest.raises(DatasetError, match="^observation_space"):
        carol.check_context_data(carol.ContextData(t, other), space, gym.spaces.Box(-1, 1, (2,), np.float32))


def test_minari_lander_dataset_works_without_the_offroad_simulator(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    minari = pytest.importorskip("minari")
    from minari.data_collector import EpisodeBuffer

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    from experiments.lunarlander.env import make_lunar_lander

    env = make_lunar_lander(-7.0, 0.0, continuous=True, max_episode_steps=60)
    env.action_space.seed(0)
    buffers = []
    for k in range(3):
        obs, _ = env.reset(seed=k)
        observations, actions, rewards, ends = [obs], [], [], []
        for _ in range(60):
            action = env.action_space.sample()
            obs, reward, terminated, truncated, _ = env.step(action)
            observations.append(obs), actions.append(action), rewards.append(float(reward))
            ends.append((terminated, truncated))
            if terminated or truncated:
                break
        buffers.append(EpisodeBuffer(id=k, observations=np.stack(observations), actions=np.stack(actions),
                                     rewards=rewards, terminations=[e[0] for e in ends],
                                     truncations=[e[1] for e in ends]))  # fmt: skip
    space = carol.load_source(SOURCES[0]).observation_space
    with pytest.warns(UserWarning):
        minari.create_dataset_from_buffers("lander/g7-v0", buffers, observation_space=space,
                                           action_space=env.action_space, data_format="arrow")  # fmt: skip
    out = tmp_path / "w.json"
    script = (
        "import runpy, sys\n"
        f"sys.argv = ['carol', 'weights', '--sources', {str(SOURCES[0])!r}, {str(SOURCES[1])!r},"
        f" '--dataset', 'lander/g7-v0', '--json', {str(out)!r}]\n"
        "runpy.run_module('carol', run_name='__main__')\n"
        "print('offroad_sim loaded:', any(m.split('.')[0] == 'offroad_sim' for m in sys.modules))\n"
    )
    env_vars = {**__import__("os").environ, "MINARI_DATASETS_PATH": str(tmp_path / "minari")}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, env=env_vars)
    assert done.returncode == 0, done.stderr
    assert "offroad_sim loaded: False" in done.stdout
    report = json.loads(out.read_text())
    assert report["data"]["episodes"] == 3 and np.isclose(sum(report["weights"]), 1.0)
