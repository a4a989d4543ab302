"""CARoL vs CARoL+ vs LfS on Pendulum (Algorithm 3, TD3 sources): env steps to reach a return threshold.

Trains TD3 sources on Pendulum with two gravities (cached under --cache), fits their transition models,
computes context weights on a target gravity, then adapts a lighter target with each method and prints JSON.
Run: python -m benchmarks.carol_pendulum   (about 10 minutes on one CPU thread; see --help)
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise

import carol


def make_env(g: float) -> gym.Env:
    return gym.make("Pendulum-v1", g=g)


def get_source(g: float, steps: int, cache: Path, seed: int) -> carol.Source:
    """Train (or load from cache) a TD3 source on Pendulum(g) and its transition model."""
    directory = cache / f"td3_g{g:g}_s{steps}_seed{seed}"
    if (directory / carol.knowledge.META_FILE).is_file():
        return carol.load_source(directory)
    env = make_env(g)
    model = TD3(
        "MlpPolicy",
        env,
        seed=seed,
        learning_starts=1000,
        policy_kwargs={"net_arch": [64, 64]},
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
    )
    model.learn(steps)
    data = carol.collect_transitions(make_env(g), 5000, seed=seed)
    transition, _ = carol.fit_transition_model(data.obs, data.actions, data.next_obs, epochs=60, seed=seed)
    source = carol.Source(f"g={g:g}", model, transition)
    carol.save_source(source, directory)
    return source


def eval_seeds(args: argparse.Namespace, first: int) -> list[int]:
    """The reset seeds of one evaluation: ``--eval-episodes`` consecutive seeds from ``first``."""
    return list(range(first, first + args.eval_episodes))


def run_method(
    name: str, sources: list[carol.Source], weights: np.ndarray, args: argparse.Namespace, seed: int
) -> dict[str, object]:
    """Adapt a target on Pendulum(target_g); evaluate every ``eval_every`` env steps."""
    settings = {
        "CARoL": {"rl_coef": 0.0, "knowledge_coef": 1.0},
        "CARoL+": {"rl_coef": 1.0, "knowledge_coef": 1.0},
        "LfS": {"rl_coef": 1.0, "knowledge_coef": 0.0},
    }[name]
    use_sources = sources if settings["knowledge_coef"] > 0 else []
    model = carol.CarolTD3(
        "MlpPolicy",
        make_env(args.target_g),
        sources=use_sources,
        weights=weights if use_sources else [],
        beta=1.0,
        learning_rate=1e-3,
        learning_starts=args.learning_starts,
        seed=seed,
        policy_kwargs={"net_arch": [48, 96, 48]},
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
        **settings,
    )
    eval_env = make_env(args.target_g)
    curve: list[tuple[int, float]] = []
    steps = 0
    start = time.perf_counter()
    while steps < args.budget:
        model.learn(args.eval_every, reset_num_timesteps=steps == 0)
        steps = model.num_timesteps
        mean = carol.evaluate_source(model, eval_env, eval_seeds(args, 1000 + seed)).mean
        curve.append((steps, round(mean, 1)))
    reached = [s for s, r in curve if r >= args.threshold]
    return {
        "steps_to_threshold": reached[0] if reached else None,
        "final_return": curve[-1][1],
        "curve": curve,
        "seconds": round(time.perf_counter() - start, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--source-g", type=float, nargs="+", default=[10.0, 4.0])
    parser.add_argument("--source-steps", type=int, default=10_000)
    parser.add_argument("--target-g", type=float, default=11.0)
    parser.add_argument("--budget", type=int, default=8_000, help="env steps per method")
    parser.add_argument("--eval-every", type=int, default=500)
    parser.add_argument("--eval-episodes", type=int, default=5)
    parser.add_argument("--learning-starts", type=int, default=500)
    parser.add_argument("--threshold", type=float, default=-200.0, help="mean return to reach")
    parser.add_argument("--temperature", type=float, default=0.1, help="similarity temperature (mean, normalized)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--cache", type=Path, default=Path("runs/carol_pendulum"))
    args = parser.parse_args()
    torch.set_num_threads(1)

    t0 = time.perf_counter()
    sources = [get_source(g, args.source_steps, args.cache, seed=0) for g in args.source_g]
    target_data = carol.collect_transitions(make_env(args.target_g), 1000, seed=123)
    errors = carol.prediction_errors([s.transition_model for s in sources], target_data)
    weights = carol.similarity_weights(errors, temperature=args.temperature)
    result: dict[str, object] = {
        "env": "Pendulum-v1",
        "target_g": args.target_g,
        "threshold": args.threshold,
        "budget_steps": args.budget,
        "sources": [s.name for s in sources],
        "prediction_errors": [round(float(e), 4) for e in errors],
        "weights": [round(float(w), 4) for w in weights],
        "sk_return_on_target": {
            s.name: round(carol.evaluate_source(s, make_env(args.target_g), eval_seeds(args, 1000)).mean, 1)
            for s in sources
        },
        "methods": {},
    }
    for name in ("CARoL+", "CARoL", "LfS"):
        runs = {seed: run_method(name, sources, weights, args, seed) for seed in args.seeds}
        hits = [r["steps_to_threshold"] for r in runs.values()]
        result["methods"][name] = {  # type: ignore[index]
            "steps_to_threshold": hits,
            "median_steps_to_threshold": (
                None if None in hits else float(np.median([h for h in hits if h is not None]))
            ),
            "runs": runs,
        }
    result["total_seconds"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
