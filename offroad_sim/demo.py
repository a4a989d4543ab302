"""`make demo`: drive the scripted pure-pursuit driver across every terrain preset and print a table.

    python -m offroad_sim.demo [--episodes 10] [--noise 0.1]

(The held-out adaptation with the shipped sources replaces this once they exist.)
"""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.table import Table
from tqdm import tqdm

from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.episodes import run_episode, summarise
from terrains import PRESETS


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=10, help="seeded episodes per terrain (positive)")
    parser.add_argument("--noise", type=float, default=0.1, help="std of the driver's action noise (>= 0)")
    args = parser.parse_args(argv)
    if args.episodes <= 0 or args.noise < 0:
        parser.error("--episodes must be positive and --noise non-negative")

    table = Table(title=f"Scripted driver, {args.episodes} episodes per terrain (seeds 0..{args.episodes - 1})")
    for column in ("terrain", "friction", "success", "|roll| deg", "|pitch| deg", "time s"):
        table.add_column(column)
    for name, preset in PRESETS.items():
        env = OffroadNavEnv(terrain=name)
        driver = ScriptedDriver(noise_std=args.noise, seed=0)
        results = [run_episode(env, driver.act, seed) for seed in tqdm(range(args.episodes), desc=name, leave=False)]
        s = summarise(results)
        low, high = preset.friction_range
        table.add_row(
            name,
            f"{low}" if low == high else f"{low}-{high}",
            f"{sum(r.success for r in results)}/{len(results)}",
            f"{s['roll_mean']:.2f} +- {s['roll_std']:.2f}",
            f"{s['pitch_mean']:.2f} +- {s['pitch_std']:.2f}",
            f"{s['time_mean']:.2f} +- {s['time_std']:.2f}",
        )
    Console().print(table)


if __name__ == "__main__":
    main()
