"""Return, success and tilt of fixed behaviours per terrain, printed as JSON: what the reward pays for, and
what a terrain lets a driver do.

    python -m benchmarks.fixed_behaviours [--episodes 12] [--behaviours still random pursuit bypass]
        [--speed 1.0] [--tilt-scale -0.1] [--terrains concrete grass rock] [--friction MU]
        [--terrain-params '{"ridge_length_max": 14}']

Behaviours: `still` (brakes in place), `random` (uniform random actions, seed 0), `pursuit` (the scripted
pure-pursuit driver heading straight for the goal at speed action --speed, no noise), `bypass` (a privileged
reactive driver: it reads the true heightmap and steers, among headings within 90 degrees of the goal
direction in 10-degree steps, to the one nearest the goal whose next 1.6 m rise less steeply than
BYPASS_SLOPE; speed action 0.6). Episode i uses env.reset(seed=i). --tilt-scale replaces the reward's tilt
weight (offroad_sim.config.RewardScales.tilt), --friction the presets' friction, --terrain-params shape
parameters of the presets' terrain kind (terrains.generators.GENERATORS[kind].defaults), to compare designs
on the same episodes.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from offroad_sim import constants as C
from offroad_sim.config import OffroadNavConfig, RewardScales
from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import run_episode, summarise
from runkit.cli import ArgumentParser, finite_float, float_range, positive_int
from runkit.errors import UsageError, fail
from terrains import CARD_PRESETS, PRESETS, TerrainSpecError

BEHAVIOURS = ("still", "random", "pursuit", "bypass")
BYPASS_SLOPE = 18.0
"""Steepest rise (degrees, between samples 0.2 m apart) the bypass driver accepts ahead."""


def bypass_driver(env: OffroadNavEnv):
    """The privileged reactive bypass behaviour (module docstring) on `env`'s true heightmap."""
    offsets = np.radians(np.arange(-90, 91, 10))
    ahead = np.linspace(0.2, 1.6, 8)

    def act(obs: np.ndarray) -> np.ndarray:
        x, y, _ = env.vehicle.position
        to_goal = math.atan2(env.goal[1] - y, env.goal[0] - x)
        here = float(env._sampler.height(np.array(x), np.array(y)))
        best, best_cost = to_goal, math.inf
        for offset in offsets:
            angle = to_goal + offset
            heights = env._sampler.height(x + ahead * math.cos(angle), y + ahead * math.sin(angle))
            rise = np.max(np.abs(np.diff(np.concatenate([[here], heights])))) / 0.2
            cost = abs(offset) + (0.0 if math.degrees(math.atan(rise)) < BYPASS_SLOPE else 10.0)
            if cost < best_cost:
                best, best_cost = angle, cost
        alpha = (best - env.vehicle.heading + math.pi) % (2 * math.pi) - math.pi
        steer = math.atan(C.WHEELBASE * 2.0 * math.sin(alpha)) / C.MAX_STEER
        return np.clip(np.array([steer, 0.6], dtype=np.float32), -1.0, 1.0)

    return act


def behaviour(name: str, speed: float, env: OffroadNavEnv):
    """The policy (obs -> action) of a fixed behaviour on `env`."""
    if name == "still":
        return lambda obs: np.array([0.0, -0.6], dtype=np.float32)  # -0.6 commands 0 m/s
    if name == "random":
        rng = np.random.default_rng(0)
        return lambda obs: rng.uniform(-1.0, 1.0, 2).astype(np.float32)
    if name == "bypass":
        return bypass_driver(env)
    return ScriptedDriver(speed=speed).act


def terrain_params(text: str | None, terrains: list[str]) -> dict[str, tuple[tuple[str, float], ...]]:
    """Each preset's params with the --terrain-params JSON object merged in, checked by TerrainSpec (UsageError
    for bad JSON, an unknown name or an out-of-range value); {} without the option."""
    if text is None:
        return {}
    try:
        params = json.loads(text)
    except ValueError as err:
        raise UsageError(f"--terrain-params: not JSON ({err})") from None
    if not isinstance(params, dict) or not all(type(v) in (int, float) for v in params.values()):
        raise UsageError("--terrain-params takes a JSON object of numbers")
    merged = {}
    for terrain in terrains:
        preset = PRESETS[terrain]
        merged[terrain] = tuple(sorted({**dict(preset.params), **{k: float(v) for k, v in params.items()}}.items()))
        try:
            preset.spec(seed=preset.seeds[0]).replace(params=dict(merged[terrain]))
        except TerrainSpecError as err:
            raise UsageError(f"--terrain-params: {err}") from None
    return merged


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="python -m benchmarks.fixed_behaviours", description=__doc__)
    parser.add_argument("--episodes", type=positive_int, default=12, help="episodes per terrain and behaviour")
    parser.add_argument("--behaviours", nargs="+", choices=BEHAVIOURS, default=list(BEHAVIOURS), help="behaviours")
    parser.add_argument("--speed", type=float_range(-1.0, 1.0), default=1.0, help="pursuit's speed action")
    parser.add_argument("--tilt-scale", type=finite_float, default=RewardScales().tilt, help="reward tilt weight")
    parser.add_argument("--terrains", nargs="+", choices=sorted(PRESETS), default=list(CARD_PRESETS), help="presets")
    parser.add_argument("--friction", type=float_range(0.05, 2.0), default=None, help="override the friction")
    parser.add_argument("--terrain-params", default=None, help="JSON object overriding the kind's shape parameters")
    args = parser.parse_args(argv)
    try:
        params = terrain_params(args.terrain_params, args.terrains)
    except UsageError as err:
        fail(str(err))
    config = OffroadNavConfig(rewards=dataclasses.replace(RewardScales(), tilt=args.tilt_scale))
    report: dict[str, dict[str, dict]] = {}
    for terrain in args.terrains:
        if params:  # this process only: the preset with the shape parameters replaced
            PRESETS[terrain] = dataclasses.replace(PRESETS[terrain], params=params[terrain])
        env = OffroadNavEnv(terrain=terrain, config=config, friction=args.friction)
        report[terrain] = {}
        for name in args.behaviours:
            results = [run_episode(env, behaviour(name, args.speed, env), seed) for seed in range(args.episodes)]
            summary = summarise(results)
            summary["return_mean"] = float(np.mean([r.episode_return for r in results]))
            summary["steps_mean"] = float(np.mean([r.steps for r in results]))
            report[terrain][name] = summary
    print(json.dumps({"tilt_scale": args.tilt_scale, "speed": args.speed, "episodes": args.episodes,
                      "friction": args.friction, "terrain_params": json.loads(args.terrain_params or "{}"),
                      "results": report}))  # fmt: skip


if __name__ == "__main__":
    main()
