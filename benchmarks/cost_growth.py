"""The cost-growth table: how step cost and sweep time grow with resolution, processes and workers, as JSON.

    python -m benchmarks.cost_growth [--steps 3000] [--env-steps 3000] [--tasks 16] [--work 20000000]
        [--sections resolution env_processes ray_workers] [--seed 0] [--json OUT [--force]]

Sections (--sections picks which run; the JSON object has one key per section run):
- resolution: OffroadNavEnv step time versus heightfield resolution, 201^2, 401^2 and 801^2 cells on the
  same 20 m x 20 m terrain (the `grass` preset's kind and params, geometry seed --seed, cell size 0.1,
  0.05, 0.025 m, fixed as a TerrainSpec). Per resolution, benchmarks.env_throughput.measure: --steps env
  steps with random actions in one process, resets included (env_us_per_step), then the physics alone
  replayed from the same states (physics_us_per_step); ratio = physics / env time per step. growth = env
  time per step at the finest resolution / at the coarsest (the goal: flat, 1.0).
- env_processes: summed env steps/s of 1 and of 2 env processes (grass preset) stepping at the same time,
  --env-steps each (benchmarks.train_throughput.env_rate); scaling = 2-process rate / 1-process rate.
- ray_workers: wall time of a fixed CPU-bound sweep (--tasks tasks of --work loop iterations) on the local
  pool with 1 and 2 workers and on a Ray cluster of 1 and 2 nodes started on this machine
  (benchmarks.sweep_scaling.measure; results checked equal).

Run it from the repository root (Ray's workers import the sweep from the working directory) on an otherwise
idle machine: every section times CPU work, and the processes and nodes of one machine share its cores.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import sweep_scaling
from benchmarks.env_throughput import measure as measure_env
from benchmarks.train_throughput import env_rate
from runkit.cli import ArgumentParser, check_output_file, nonnegative_int, positive_int
from runkit.errors import UsageError, fail
from runkit.runs import write_json
from runkit.sweep import check_backend
from terrains import get_preset

SECTIONS = ("resolution", "env_processes", "ray_workers")
PRESET = "grass"
"""The terrain preset every env section steps on."""
CELL_SIZES = (0.1, 0.05, 0.025)
"""Heightfield cell sizes of the resolution section, metres: 201, 401, 801 samples per side on 20 m."""
PROCESSES = (1, 2)
"""Env process counts of the env_processes section."""


def resolution(steps: int, seed: int) -> dict[str, Any]:
    """Env and physics-only time per step (microseconds) at each of CELL_SIZES on the PRESET terrain of
    geometry `seed`, `steps` random-action env steps each."""
    base = get_preset(PRESET).spec(seed=seed)
    rows = []
    for cell_size in CELL_SIZES:
        spec = base.replace(cell_size=cell_size)
        row = measure_env(spec, steps, seed)
        rows.append({"cells_per_side": spec.shape[1], "cell_size_m": cell_size,
                     "env_us_per_step": round(1e6 / row["env_steps_per_s"], 1),
                     "physics_us_per_step": round(1e6 / row["physics_limit_steps_per_s"], 1),
                     **row})  # fmt: skip
    return {"preset": PRESET, "size_m": [base.size_x, base.size_y], "seed": seed, "rows": rows,
            "growth": round(rows[-1]["env_us_per_step"] / rows[0]["env_us_per_step"], 3)}  # fmt: skip


def env_processes(steps: int, seed: int) -> dict[str, Any]:
    """Summed env steps/s of each of PROCESSES env processes stepping together, `steps` each."""
    rows = [{"processes": n, "env_steps_per_s": round(env_rate(PRESET, n, steps, seed), 1)} for n in PROCESSES]
    return {"preset": PRESET, "steps_per_process": steps, "seed": seed, "rows": rows,
            "scaling": round(rows[-1]["env_steps_per_s"] / rows[0]["env_steps_per_s"], 3)}  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="python -m benchmarks.cost_growth", description=__doc__)
    parser.add_argument("--steps", type=positive_int, default=3000, help="env steps per resolution")
    parser.add_argument("--env-steps", type=positive_int, default=3000, help="env steps per process (env_processes)")
    parser.add_argument("--tasks", type=positive_int, default=sweep_scaling.TASKS, help="sweep tasks (ray_workers)")
    parser.add_argument("--work", type=positive_int, default=sweep_scaling.WORK, help="loop length (ray_workers)")
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS),
                        help="sections to run (default: all three)")  # fmt: skip
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the terrain, the envs and the actions")
    parser.add_argument("--json", type=Path, default=None, help="also write the result here")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    args = parser.parse_args(argv)
    try:
        if "ray_workers" in args.sections:
            check_backend("ray", None)
        if args.json is not None:
            check_output_file(args.json, "--json", args.force)
    except UsageError as err:
        fail(str(err))
    np.random.seed(args.seed)
    result: dict[str, Any] = {"cpu_count": os.cpu_count()}
    if "resolution" in args.sections:
        result["resolution"] = resolution(args.steps, args.seed)
    if "env_processes" in args.sections:
        result["env_processes"] = env_processes(args.env_steps, args.seed)
    if "ray_workers" in args.sections:
        result["ray_workers"] = sweep_scaling.measure(args.tasks, args.work)
    print(json.dumps(result, indent=2))
    if args.json is not None:
        write_json(args.json, result)


if __name__ == "__main__":
    main()
