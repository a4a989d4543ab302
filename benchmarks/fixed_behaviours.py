"""Return, success and tilt of fixed behaviours per terrain, printed as JSON: what the reward pays for.

    python -m benchmarks.fixed_behaviours [--episodes 12] [--behaviours still random pursuit]
        [--speed 1.0] [--tilt-scale -0.1] [--terrains concrete grass rock]

Behaviours: `still` (brakes in place), `random` (uniform random actions, seed 0), `pursuit` (the scripted
pure-pursuit driver heading straight for the goal at speed action --speed, no noise). Episode i uses
env.reset(seed=i). --tilt-scale replaces the reward's tilt weight (offroad_sim.config.RewardScales.tilt),
to compare reward designs on the same episodes.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from offroad_sim.config import OffroadNavConfig, RewardScales
from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import run_episode, summarise
from runkit.cli import ArgumentParser, finite_float, float_range, positive_int
from terrains import PRESETS

BEHAVIOURS = ("still", "random", "pursuit")


def behaviour(name: str, speed: float):
    """The policy (obs -> action) of a fixed behaviour."""
    if name == "still":
        return lambda obs: np.array([0.0, -0.6], dtype=np.float32)  # -0.6 commands 0 m/s
    if name == "random":
        rng = np.random.default_rng(0)
        return lambda obs: rng.uniform(-1.0, 1.0, 2).astype(np.float32)
    return ScriptedDriver(speed=speed).act


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="python -m benchmarks.fixed_behaviours", description=__doc__)
    parser.add_argument("--episodes", type=positive_int, default=12, help="episodes per terrain and behaviour")
    parser.add_argument("--behaviours", nargs="+", choices=BEHAVIOURS, default=list(BEHAVIOURS), help="behaviours")
    parser.add_argument("--speed", type=float_range(-1.0, 1.0), default=1.0, help="pursuit's speed action")
    parser.add_argument("--tilt-scale", type=finite_float, default=RewardScales().tilt, help="reward tilt weight")
    parser.add_argument("--terrains", nargs="+", choices=sorted(PRESETS), default=list(PRESETS), help="presets")
    args = parser.parse_args(argv)
    config = OffroadNavConfig(rewards=dataclasses.replace(RewardScales(), tilt=args.tilt_scale))
    report: dict[str, dict[str, dict]] = {}
    for terrain in args.terrains:
        env = OffroadNavEnv(terrain=terrain, config=config)
        report[terrain] = {}
        for name in args.behaviours:
            results = [run_episode(env, behaviour(name, args.speed), seed) for seed in range(args.episodes)]
            summary = summarise(results)
            summary["return_mean"] = float(np.mean([r.episode_return for r in results]))
            summary["steps_mean"] = float(np.mean([r.steps for r in results]))
            report[terrain][name] = summary
    print(json.dumps({"tilt_scale": args.tilt_scale, "speed": args.speed, "episodes": args.episodes,
                      "results": report}))  # fmt: skip


if __name__ == "__main__":
    main()
