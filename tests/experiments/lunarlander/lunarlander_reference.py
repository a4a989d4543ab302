"""Reference outputs of the shipped LunarLander sources on a fixed set of observations.

Whole Box2D episodes are chaotic: a last-bit difference in one network output (another CPU's float
summation order) changes an episode's return by tens of points, so episode returns recorded on one machine
cannot be compared on another. What carries over is each network's output on a fixed input, which moves by
about 1e-6 between CPUs. ``data/shipped_outputs.npz`` stores, per algorithm, 200 observations (from rollouts
on the four source tasks) plus a few edge observations, fixed actions for the transition models, and what the
shipped models give on them: TD3 deterministic actions, DQN Q-values, transition-model predictions; with the
sha256 of each model file.

Regenerate it after re-exporting the sources (it is small; commit it with the new sources):

    .venv/bin/python tests/experiments/lunarlander/lunarlander_reference.py
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import torch

DATA = Path(__file__).parent / "data" / "shipped_outputs.npz"
ALGORITHMS = ("td3", "dqn")
#: Observations per source task from its own deterministic policy and from uniform random actions.
POLICY_OBS, RANDOM_OBS = 25, 25
#: Edge observations: the observation space's bounds, all zeros, and a landed lander at rest.
EDGE_OBS = np.array(
    [
        [-2.5, -2.5, -10.0, -10.0, -2 * np.pi, -10.0, 0.0, 0.0],
        [2.5, 2.5, 10.0, 10.0, 2 * np.pi, 10.0, 1.0, 1.0],
        [0.0] * 8,
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0],
    ],
    dtype=np.float32,
)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def model_files(root: Path, algorithm: str, name: str) -> dict[str, Path]:
    folder = root / algorithm / name
    return {"model": folder / "model.zip", "transition": folder / "transition.pt"}


def outputs(sources, algorithm: str, obs: np.ndarray, actions: np.ndarray) -> dict[str, np.ndarray]:
    """The shipped models' deterministic outputs on ``obs``: stacked over the sources (T1..T4)."""
    policy, transition = [], []
    with torch.no_grad():
        for source in sources:
            if algorithm == "td3":
                act, _ = source.model.predict(obs, deterministic=True)
                policy.append(np.asarray(act, dtype=np.float32))
            else:
                q = source.model.q_net(torch.as_tensor(obs, dtype=torch.float32))
                policy.append(q.numpy().astype(np.float32))
            transition.append(source.transition_model.predict(obs, actions).astype(np.float32))
    key = "actions" if algorithm == "td3" else "q_values"
    return {key: np.stack(policy), "transition": np.stack(transition)}


def _observations(sources, algorithm: str, seed: int) -> np.ndarray:
    from experiments.lunarlander.env import make_lunar_lander
    from experiments.lunarlander.sources import SOURCE_EPISODE_STEPS, continuous
    from experiments.lunarlander.tasks import SOURCE_TASKS

    rng = np.random.default_rng(seed)
    collected = []
    for k, source in enumerate(sources):
        env = make_lunar_lander(
            *SOURCE_TASKS[source.name], continuous=continuous(algorithm), max_episode_steps=SOURCE_EPISODE_STEPS
        )
        env.action_space.seed(seed + k)
        for use_policy, count in ((True, POLICY_OBS), (False, RANDOM_OBS)):
            # Every 4th step of as many episodes as it takes: states from take-off to touch-down.
            obs, _ = env.reset(seed=seed + 100 * k + int(use_policy))
            taken, step = [], 0
            while len(taken) < count:
                if step % 4 == 0:
                    taken.append(obs)
                action = source.model.predict(obs, deterministic=True)[0] if use_policy else env.action_space.sample()
                obs, _, terminated, truncated, _ = env.step(action)
                step += 1
                if terminated or truncated:
                    obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
            collected += taken
    return np.concatenate([np.asarray(collected, dtype=np.float32), EDGE_OBS])


def regenerate(root: Path, out: Path = DATA, seed: int = 20_000) -> None:
    from experiments.lunarlander.context import load_sources

    torch.set_num_threads(1)
    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, object] = {"seed": seed, "sha256": {}, "versions": {}}
    for algorithm in ALGORITHMS:
        sources = load_sources(root, algorithm)
        obs = _observations(sources, algorithm, seed)
        rng = np.random.default_rng(seed + 1)
        if algorithm == "td3":
            actions = rng.uniform(-1.0, 1.0, size=(len(obs), 2)).astype(np.float32)
        else:
            actions = rng.integers(0, 4, size=len(obs)).astype(np.int64)
        arrays[f"{algorithm}_obs"], arrays[f"{algorithm}_transition_actions"] = obs, actions
        for key, value in outputs(sources, algorithm, obs, actions).items():
            arrays[f"{algorithm}_{key}"] = value
        for source in sources:
            for kind, path in model_files(root, algorithm, source.name).items():
                meta["sha256"][f"{algorithm}/{source.name}/{kind}"] = sha256(path)  # type: ignore[index]
    from importlib.metadata import version

    meta["versions"] = {name: version(name) for name in ("torch", "stable-baselines3", "numpy", "gymnasium")}
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    print(f"wrote {out} ({out.stat().st_size} bytes)")


if __name__ == "__main__":
    repo = Path(__file__).resolve().parents[3]
    sys.path.insert(0, str(repo))
    regenerate(repo / "policies" / "lunarlander")
