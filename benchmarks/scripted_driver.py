"""Success of the scripted pure-pursuit driver per terrain, printed as JSON.

    python -m benchmarks.scripted_driver [--episodes 50] [--noise 0.0] [--terrains concrete grass rock]

Episode i uses env.reset(seed=i) (terrain, friction, start and goal all follow from it).
"""

from __future__ import annotations

import argparse
import json

from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import run_episode, summarise
from terrains import PRESETS


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=50, help="episodes per terrain (seeds 0..N-1)")
    parser.add_argument("--noise", type=float, default=0.0, help="std of the driver's action noise")
    parser.add_argument(
        "--terrains",
        nargs="+",
        choices=sorted(PRESETS),
        default=["concrete", "grass", "rock"],
        help="terrain presets to drive",
    )
    args = parser.parse_args(argv)
    if args.episodes <= 0 or args.noise < 0:
        parser.error("--episodes must be positive and --noise non-negative")
    report = {}
    for terrain in args.terrains:
        env = OffroadNavEnv(terrain=terrain)
        driver = ScriptedDriver(noise_std=args.noise, seed=0)
        report[terrain] = summarise(run_episode(env, driver.act, seed) for seed in range(args.episodes))
    print(json.dumps({"driver": "pure_pursuit", "noise_std": args.noise, "results": report}))


if __name__ == "__main__":
    main()
