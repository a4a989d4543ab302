"""Cost of one single-transition carol.OnlineWeights.update, in microseconds, for 2, 3 and 4 sources, as JSON.

    python -m benchmarks.online_weights_speed [--repeats 7] [--updates 2000] [--seed 0] [--json OUT [--force]]

The sources are the shipped off-road transition models (policies/concrete and policies/grass transition.pt,
23-d observation, 2-d action, MLP 16-32-16), cycled to make 3 and 4 sources (the cost depends on the
architecture, not on the values). Each repeat times --updates updates of one random transition, after as
many untimed warm-up updates; `us_per_update` is the median wall time over --repeats, `us_per_update_range`
the fastest and slowest repeat, `cpu_us_per_update` the median process CPU time (on a machine shared with
other work it leaves out the time the process waits for a core). `torch_forward_us_per_model` is, for
comparison, the median wall time of one torch forward of one model on one transition
(TransitionModel.predict). Run it on an otherwise idle machine: it times CPU work.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import torch

from carol import OnlineWeights, TransitionModel, load_transition_model
from runkit.cli import ArgumentParser, check_output_file, nonnegative_int, positive_int
from runkit.errors import UsageError, fail
from runkit.runs import write_json

ROOT = Path(__file__).resolve().parents[1]
MODELS = ("concrete", "grass")
"""The shipped sources whose transition.pt are timed."""
SOURCE_COUNTS = (2, 3, 4)


def median_us(call: Callable[[], Any], repeats: int, calls: int) -> dict[str, float]:
    """Microseconds per `call` over `repeats` timed runs of `calls` calls each (after `calls` untimed ones):
    the median wall time, its fastest and slowest run, and the median process CPU time."""
    for _ in range(calls):
        call()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        for _ in range(calls):
            call()
        wall.append((time.perf_counter() - start) / calls * 1e6)
        cpu.append((time.process_time() - start_cpu) / calls * 1e6)
    return {"median": float(np.median(wall)), "fastest": min(wall), "slowest": max(wall), "cpu": float(np.median(cpu))}


def measure(models: list[TransitionModel], repeats: int, updates: int, seed: int) -> list[dict[str, Any]]:
    """One row per count in SOURCE_COUNTS: the update cost with that many sources (models cycled)."""
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=models[0].obs_dim)
    action = rng.uniform(-1, 1, size=models[0].action_dim)
    next_obs = obs + 0.01 * rng.normal(size=obs.shape)
    rows = []
    for n in SOURCE_COUNTS:
        online = OnlineWeights([models[i % len(models)] for i in range(n)], 0.1, half_life=20.0)
        t = median_us(partial(online.update, obs, action, next_obs), repeats, updates)
        rows.append({"sources": n, "us_per_update": round(t["median"], 2),
                     "us_per_update_range": [round(t["fastest"], 2), round(t["slowest"], 2)],
                     "cpu_us_per_update": round(t["cpu"], 2)})  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="python -m benchmarks.online_weights_speed", description=__doc__)
    parser.add_argument("--repeats", type=positive_int, default=7, help="timed runs per source count")
    parser.add_argument("--updates", type=positive_int, default=2000, help="updates per timed run")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the timed transition")
    parser.add_argument("--json", type=Path, default=None, help="also write the result here")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    args = parser.parse_args(argv)
    try:
        if args.json is not None:
            check_output_file(args.json, "--json", args.force)
    except UsageError as err:
        fail(str(err))
    torch.set_num_threads(1)
    models = [load_transition_model(ROOT / "policies" / name / "transition.pt") for name in MODELS]
    obs, action = np.zeros((1, models[0].obs_dim), np.float32), np.zeros((1, models[0].action_dim), np.float32)
    torch_us = median_us(partial(models[0].predict, obs, action), args.repeats, args.updates)["median"]
    result = {
        "cpu_count": os.cpu_count(),
        "models": [f"policies/{name}/transition.pt" for name in MODELS],
        "repeats": args.repeats,
        "updates_per_repeat": args.updates,
        "rows": measure(models, args.repeats, args.updates, args.seed),
        "torch_forward_us_per_model": round(torch_us, 2),
    }
    print(json.dumps(result, indent=2))
    if args.json is not None:
        write_json(args.json, result)


if __name__ == "__main__":
    main()
