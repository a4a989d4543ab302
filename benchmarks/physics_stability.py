"""Random-action stress test of the physics: warnings and divergences per terrain, printed as JSON.

python -m benchmarks.physics_stability [--steps 100000] [--terrains concrete grass rock]
python -m benchmarks.physics_stability --frictions 1e-6 1e-4 1e-3 0.01 0.02 0.05 0.1 [--resets 100]

The second form is the friction-floor scan behind `terrains.spec.MIN_FRICTION`: for each terrain and
friction, `--resets` resets (one seeded, then unseeded: a new geometry every 10) each followed by up to
`--steps-per-reset` random uniform steps. Frictions below MIN_FRICTION are rejected by TerrainSpec, so the
scan writes them straight into the compiled model's terrain geom after each terrain draw (bypassing the
validation on purpose). Per (terrain, friction) it reports resets whose 0.5 s settle raised a divergence
warning (MuJoCo then auto-resets the state), resets that end with the car "lost" without any warning (more
than 1 m from its drop point, off the map, or below the terrain), step divergences, steps where the car is
lost, and every MuJoCo warning kind's count.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import mujoco
import numpy as np
from tqdm import tqdm

from offroad_sim.env import OffroadNavEnv
from offroad_sim.scene import set_friction
from terrains import PRESETS

WARNING_NAMES = [mujoco.mjtWarning(i).name.removeprefix("mjWARN_").lower() for i in range(mujoco.mjtWarning.mjNWARNING)]
"""MuJoCo's warning kinds in `data.warning` order (MuJoCo 4: inertia, contactfull, cnstrfull, badqpos,
badqvel, badqacc, badctrl)."""
_DIVERGENCE = [WARNING_NAMES.index(n) for n in ("badqpos", "badqvel", "badqacc")]


def stress(terrain: str, steps: int, seed: int) -> dict[str, object]:
    env = OffroadNavEnv(terrain=terrain)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    diverged = episodes = 0
    warnings = np.zeros_like(env.data.warning.number)
    start = time.perf_counter()
    for _ in tqdm(range(steps), desc=terrain, mininterval=5):
        _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
        diverged += info["physics_diverged"]
        if terminated or truncated:
            warnings += env.data.warning.number  # mj_resetData in reset clears the counters
            env.reset()
            episodes += 1
    warnings += env.data.warning.number
    return {
        "steps": steps,
        "episodes": episodes,
        "diverged": diverged,
        "seconds": round(time.perf_counter() - start, 1),
        "warnings": dict(zip(WARNING_NAMES, warnings.tolist(), strict=True)),
    }


def _force_friction(env: OffroadNavEnv, mu: float) -> list[np.ndarray]:
    """Make every later reset of `env` settle and drive at friction `mu`, even below MIN_FRICTION (written
    into the model after the env's terrain draw). Returns a list that receives each reset's drop point."""
    draw, place = env._draw_terrain, env.vehicle.place
    drops: list[np.ndarray] = []

    def forced_draw(new_geometry: bool) -> None:
        draw(new_geometry)
        set_friction(env.model, mu)

    def recorded_place(x: float, y: float, z: float, heading: float) -> None:
        drops.append(np.array([x, y, z]))
        place(x, y, z, heading)

    env._draw_terrain = forced_draw
    env.vehicle.place = recorded_place
    return drops


def _lost(env: OffroadNavEnv, drop: np.ndarray | None = None) -> bool:
    """The car is somewhere a valid simulation cannot put it: non-finite, off the map, more than 0.1 m below
    the terrain under its centre, or (after settling) more than 1 m from its drop point."""
    x, y, z = env.data.qpos[env.vehicle.root_qpos : env.vehicle.root_qpos + 3]
    if not np.isfinite(env.data.qpos).all() or not np.isfinite(env.data.qvel).all():
        return True
    if abs(x) > env.half_extent[0] or abs(y) > env.half_extent[1]:
        return True
    if z < float(env._sampler.height(np.array(x), np.array(y))) - 0.1:
        return True
    return drop is not None and math.hypot(x - drop[0], y - drop[1]) > 1.0


def friction_scan(terrain: str, mu: float, resets: int, steps_per_reset: int, seed: int) -> dict[str, object]:
    """Settle and random-drive `resets` times on `terrain` at friction `mu` (see the module docstring)."""
    env = OffroadNavEnv(terrain=terrain)
    drops = _force_friction(env, mu)
    rng = np.random.default_rng(seed)
    counts = dict.fromkeys(("reset_warned", "reset_lost", "steps", "step_diverged", "step_lost"), 0)
    warnings = np.zeros_like(env.data.warning.number)
    settle_shift = []
    start = time.perf_counter()
    for i in range(resets):
        env.reset(seed=seed if i == 0 else None)
        drop = drops[-1]
        warned = bool(env.data.warning.number[_DIVERGENCE].any())  # counters cleared by mj_resetData in reset
        lost = not warned and _lost(env, drop)
        counts["reset_warned"] += warned
        counts["reset_lost"] += lost
        if warned or lost:
            warnings += env.data.warning.number
            continue
        settle_shift.append(math.hypot(*(env.data.qpos[:2] - drop[:2])))
        for _ in range(steps_per_reset):
            _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2))
            counts["steps"] += 1
            if info["physics_diverged"]:
                counts["step_diverged"] += 1
                break
            if _lost(env):
                counts["step_lost"] += 1
                break
            if terminated or truncated:
                break
        warnings += env.data.warning.number
    return {
        "terrain": terrain,
        "friction": mu,
        "resets": resets,
        **counts,
        "max_settle_shift_m": round(max(settle_shift, default=float("nan")), 3),
        "warnings": dict(zip(WARNING_NAMES, warnings.tolist(), strict=True)),
        "seconds": round(time.perf_counter() - start, 1),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        allow_abbrev=False,
        description=__doc__,
        formatter_class=type("F", (argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter), {}),
    )
    parser.add_argument("--steps", type=int, default=100_000, help="env steps per terrain")
    parser.add_argument("--seed", type=int, default=0, help="seed of env and actions")
    parser.add_argument("--terrains", nargs="+", choices=sorted(PRESETS), default=["concrete", "grass", "rock"])
    parser.add_argument("--frictions", nargs="+", type=float, default=None, help="run the friction-floor scan")
    parser.add_argument("--resets", type=int, default=100, help="friction scan: resets per terrain and friction")
    parser.add_argument("--steps-per-reset", type=int, default=100, help="friction scan: random steps per reset")
    args = parser.parse_args(argv)
    if args.steps <= 0 or args.resets <= 0 or args.steps_per_reset < 0:
        parser.error("--steps and --resets must be positive, --steps-per-reset non-negative")
    if args.frictions is not None:
        if not all(math.isfinite(mu) and mu > 0 for mu in args.frictions):
            parser.error("--frictions must be positive and finite")
        rows = []
        for terrain in args.terrains:
            for mu in args.frictions:
                rows.append(friction_scan(terrain, mu, args.resets, args.steps_per_reset, args.seed))
                print(json.dumps(rows[-1]), flush=True)
        return
    print(json.dumps({t: stress(t, args.steps, args.seed) for t in args.terrains}))


if __name__ == "__main__":
    main()
