"""Behaviour fingerprints that a refactoring must not change: env streams, shipped-source weights, artifacts.

    python tests/behaviour/fingerprint.py --record   # after a deliberate change of behaviour

- For each preset, the sha256 of a 600-step stream of (obs float32, reward float64) under fixed random
  actions from env.reset(seed=7), auto-reset (unseeded) at each episode end.
- The similarity errors and weights (T = 0.1, normalised mean error) of the shipped concrete and grass
  sources on a stored context (tests/behaviour/fixed_context.npz: two scripted episodes on rock).
- The sha256 of every file under policies/.

Bitwise results are a property of one machine (CPU, package versions): where the recording's machine
signature matches, the test compares sha256s; elsewhere it compares the first steps of each stream and the
weights within tolerances that do not amplify rounding.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
RECORD = HERE / "fingerprint.json"
PREFIX = HERE / "stream_prefix.npz"
CONTEXT = HERE / "fixed_context.npz"
PRESETS = ("concrete", "grass", "rock")
STEPS, PREFIX_STEPS, RESET_SEED = 600, 20, 7


def machine_signature() -> str:
    """CPU model and flags plus the versions of the numerics packages: equal signatures, equal bits."""
    import importlib.metadata

    packages = ("mujoco", "numpy", "torch", "stable-baselines3", "gymnasium")
    versions = {name: importlib.metadata.version(name) for name in packages}
    cpu = ""
    try:
        info = Path("/proc/cpuinfo").read_text().splitlines()
        cpu = next(line for line in info if line.startswith("model name")) + next(
            line for line in info if line.startswith("flags")
        )
    except (OSError, StopIteration):
        cpu = platform.processor()
    text = cpu + json.dumps(versions, sort_keys=True) + platform.machine()
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def stream(preset: str) -> tuple[str, np.ndarray]:
    """(sha256 of the 600-step stream, its first PREFIX_STEPS rows as float64 [obs..., reward])."""
    from offroad_sim.env import OffroadNavEnv

    env = OffroadNavEnv(terrain=preset)
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (STEPS, 2)).astype(np.float32)
    digest, rows = hashlib.sha256(), []
    obs, _ = env.reset(seed=RESET_SEED)
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        digest.update(np.asarray(obs, np.float32).tobytes() + np.float64(reward).tobytes())
        rows.append(np.append(np.asarray(obs, np.float64), reward))
        if terminated or truncated:
            obs, _ = env.reset()
    return digest.hexdigest(), np.array(rows[:PREFIX_STEPS])


def record_context() -> None:
    """Write CONTEXT: two scripted episodes on rock (reset seeds 300000, 300001)."""
    from offroad_sim.driver import ScriptedDriver
    from offroad_sim.env import OffroadNavEnv
    from offroad_sim.sources.context_data import collect_episodes

    data, _ = collect_episodes(
        OffroadNavEnv(terrain="rock"), ScriptedDriver(noise_std=0.3, seed=0).act, [300_000, 300_001], progress=False
    )
    np.savez_compressed(CONTEXT, obs=data.obs, actions=data.actions, next_obs=data.next_obs)


def weights() -> tuple[np.ndarray, np.ndarray]:
    """(errors, weights) of the shipped concrete and grass sources on CONTEXT."""
    from carol import load_source, prediction_errors, similarity_weights

    with np.load(CONTEXT) as stored:
        context = dict(stored)
    models = [load_source(REPO / "policies" / name).transition_model for name in ("concrete", "grass")]
    errors = prediction_errors(models, (context["obs"], context["actions"], context["next_obs"]))
    return errors, similarity_weights(errors, 0.1)


def artifacts() -> dict[str, str]:
    """Relative path -> sha256 of every shipped artifact under policies/ (not a training run's checkpoint/,
    which git ignores)."""
    root = REPO / "policies"
    return {
        str(p.relative_to(REPO)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file() and "checkpoint" not in p.relative_to(root).parts
    }


def measure() -> tuple[dict, dict[str, np.ndarray]]:
    """The fingerprint (JSON-ready) and the stream prefixes."""
    streams, prefixes = {}, {}
    for preset in PRESETS:
        streams[preset], prefixes[preset] = stream(preset)
    errors, w = weights()
    record = {
        "machine": machine_signature(),
        "streams": streams,
        "weights_sha256": hashlib.sha256(np.asarray(errors, np.float64).tobytes() + w.tobytes()).hexdigest(),
        "errors": errors.tolist(),
        "weights": w.tolist(),
        "artifacts": artifacts(),
    }
    return record, prefixes


def main() -> None:
    parser = argparse.ArgumentParser(
        prog="python tests/behaviour/fingerprint.py", description=__doc__, allow_abbrev=False
    )
    parser.add_argument("--record", action="store_true", help="write the fingerprint files (else print JSON)")
    args = parser.parse_args()
    if args.record and not CONTEXT.is_file():
        record_context()
    record, prefixes = measure()
    if args.record:
        RECORD.write_text(json.dumps(record, indent=1) + "\n")
        np.savez_compressed(PREFIX, **prefixes)
    print(json.dumps({k: v for k, v in record.items() if k != "artifacts"}, indent=1))


if __name__ == "__main__":
    main()
