"""Soak test of OffroadNavEnv: millions of steps at the edges of the accepted inputs, every failure counted.

    python -m benchmarks.soak [--steps 1000000] [--workers N] [--seed 0] [--json OUT [--force]]

The steps are split evenly over 18 conditions: each preset (concrete, grass, rock) x friction (MIN_FRICTION,
the preset's own, MAX_FRICTION) x action mode (uniform: each component uniform in [-1, 1]; bang-bang: each
component in {-1, +1}, flipping sign after a random hold of 1-20 steps, independently). Each condition runs
in chunks (jobs) of at most --chunk steps, each job seeded from (--seed, job index) and started with a seeded
reset; a reset follows every episode end, and with probability --reset-prob per step a seeded reset (a new
geometry and start) interrupts the episode. Jobs run in --workers processes; the counts depend only on
--seed, --steps, --chunk and --reset-prob, not on the number of workers.

Printed (and written to OUT) as one JSON object: steps, episodes, resets, exceptions (count, by type, the
first few with messages), step and reset divergences (info["physics_diverged"]), non-finite observations
and rewards, observations outside observation_space (shape, dtype or bounds), every MuJoCo warning kind's
count (data.warning, summed over episodes), terminations by cause, the smallest chassis clearance above the
terrain seen after any step, per-condition rows, wall time and steps/s. `failures` is the sum of the
failure counts (exceptions, divergences, non-finite values, out-of-bounds observations, warnings); when
it is not 0 the command names them on stderr and exits with status 1.
"""

from __future__ import annotations

import concurrent.futures
import json
import math
import multiprocessing
import os
import signal
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from runkit.cli import ArgumentParser, check_output_file, float_range, nonnegative_int, positive_int
from runkit.errors import UsageError, fail
from runkit.provenance import git_commit, versions
from runkit.runs import write_json

WARNING_NAMES = [
    mujoco.mjtWarning(i).name.removeprefix("mjWARN_").lower() for i in range(int(mujoco.mjtWarning.mjNWARNING))
]
"""MuJoCo's warning kinds in `data.warning` order."""
PRESET_NAMES = ("concrete", "grass", "rock")
ACTION_MODES = ("uniform", "bangbang")
FAILURE_KEYS = (
    "worker_deaths",
    "exceptions",
    "step_divergences",
    "reset_divergences",
    "nonfinite_obs",
    "nonfinite_rewards",
    "obs_out_of_bounds",
)
MAX_EXAMPLES = 5
"""Exceptions kept with their message and traceback tail (the first ones, in job order)."""


def conditions() -> list[dict[str, Any]]:
    """The 18 (terrain, friction, action mode) conditions; friction None means the preset's own."""
    from terrains.spec import MAX_FRICTION, MIN_FRICTION

    return [
        {"terrain": terrain, "friction": friction, "actions": mode}
        for terrain in PRESET_NAMES
        for friction in (MIN_FRICTION, None, MAX_FRICTION)
        for mode in ACTION_MODES
    ]


def plan(steps: int, chunk: int) -> list[dict[str, Any]]:
    """Jobs covering `steps` steps: each condition gets an equal share (the first ones one more when it
    does not divide), cut into chunks of at most `chunk` steps. Job i is seeded from (seed, i)."""
    conds = conditions()
    jobs = []
    for c, cond in enumerate(conds):
        share = steps // len(conds) + (c < steps % len(conds))
        n_chunks = max(1, math.ceil(share / chunk))
        for k in range(n_chunks):
            part = share // n_chunks + (k < share % n_chunks)
            if part:
                jobs.append({**cond, "condition": c, "steps": part})
    for i, job in enumerate(jobs):
        job["job"] = i
    return jobs


class _BangBang:
    """Each action component in {-1, +1}, flipping sign after a random hold of 1-20 steps."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.action = rng.choice([-1.0, 1.0], size=2)
        self.hold = rng.integers(1, 21, size=2)

    def __call__(self) -> np.ndarray:
        self.hold -= 1
        for i in np.flatnonzero(self.hold <= 0):
            self.action[i] = -self.action[i]
            self.hold[i] = self.rng.integers(1, 21)
        return self.action.copy()


def _zero_counts() -> dict[str, Any]:
    return {
        "worker_deaths": 0,
        "steps": 0,
        "episodes": 0,
        "resets": 0,
        "seeded_resets": 0,
        **dict.fromkeys(FAILURE_KEYS, 0),
        "exception_types": {},
        "exception_examples": [],
        "mujoco_warnings": dict.fromkeys(WARNING_NAMES, 0),
        "terminations": dict.fromkeys(("success", "rollover", "off_map", "diverged", "timeout"), 0),
        "min_clearance_m": math.inf,
    }


def run_job(job: dict[str, Any], seed: int, reset_prob: float) -> dict[str, Any]:
    """Run one job (see `plan`) and return its counts."""
    from offroad_sim.env import OffroadNavEnv

    counts = _zero_counts()
    rng = np.random.default_rng([seed, job["job"]])

    def record_exception(exc: BaseException, where: str) -> None:
        counts["exceptions"] += 1
        name = type(exc).__name__
        counts["exception_types"][name] = counts["exception_types"].get(name, 0) + 1
        if len(counts["exception_examples"]) < MAX_EXAMPLES:
            counts["exception_examples"].append(
                {
                    "job": job["job"],
                    "where": where,
                    "type": name,
                    "message": str(exc)[:500],
                    "traceback": traceback.format_exc(limit=-3)[-1500:],
                }
            )

    try:
        env = OffroadNavEnv(terrain=job["terrain"], friction=job["friction"])
    except Exception as exc:  # noqa: BLE001 - counted; the job's steps are then missing from the total
        record_exception(exc, "construction")
        return counts
    space = env.observation_space
    low, high = space.low, space.high
    uniform = job["actions"] == "uniform"
    bangbang = None if uniform else _BangBang(rng)

    def check_obs(obs: Any) -> None:
        obs = np.asarray(obs)
        if obs.shape != space.shape or obs.dtype != space.dtype:
            counts["obs_out_of_bounds"] += 1
            return
        if not np.isfinite(obs).all():
            counts["nonfinite_obs"] += 1
        if not (np.all(obs >= low) and np.all(obs <= high)):  # NaN fails both: counted here too
            counts["obs_out_of_bounds"] += 1

    def harvest_warnings() -> None:  # mj_resetData (inside reset) clears the counters: collect them first
        for name, n in zip(WARNING_NAMES, env.data.warning.number.tolist(), strict=True):
            counts["mujoco_warnings"][name] += int(n)

    def reset(seeded: bool) -> bool:
        harvest_warnings()
        counts["resets"] += 1
        counts["seeded_resets"] += seeded
        try:
            obs, info = env.reset(seed=int(rng.integers(2**31)) if seeded else None)
        except Exception as exc:  # noqa: BLE001 - the soak counts every exception
            record_exception(exc, "reset")
            return False
        check_obs(obs)
        counts["reset_divergences"] += bool(info["physics_diverged"])
        return True

    ok = reset(seeded=True)
    for _ in range(job["steps"]):
        if not ok:  # the last reset raised: try a fresh seeded one instead of stepping a broken env
            ok = reset(seeded=True)
            continue
        action = rng.uniform(-1.0, 1.0, 2) if uniform else bangbang()
        try:
            obs, reward, terminated, truncated, info = env.step(action)
        except Exception as exc:  # noqa: BLE001
            record_exception(exc, "step")
            ok = reset(seeded=True)
            continue
        counts["steps"] += 1
        check_obs(obs)
        if not math.isfinite(reward):
            counts["nonfinite_rewards"] += 1
        if info["physics_diverged"]:
            counts["step_divergences"] += 1
        else:
            x, y, z = info["position"]
            clearance = z - float(env._sampler.height(np.array(x), np.array(y)))
            counts["min_clearance_m"] = min(counts["min_clearance_m"], clearance)
        if terminated or truncated:
            counts["episodes"] += 1
            cause = (
                "diverged"
                if info["physics_diverged"]
                else "success"
                if info["is_success"]
                else "rollover"
                if info["reward_rollover"]
                else "off_map"
                if info["reward_off_map"]
                else "timeout"
            )
            counts["terminations"][cause] += 1
            ok = reset(seeded=False)
        elif rng.random() < reset_prob:
            ok = reset(seeded=True)
    harvest_warnings()
    return counts


def _merge(total: dict[str, Any], part: dict[str, Any]) -> None:
    for key, value in part.items():
        if key == "exception_examples":
            total[key].extend(value[: MAX_EXAMPLES - len(total[key])])
        elif key == "min_clearance_m":
            total[key] = min(total[key], value)
        elif isinstance(value, dict):
            for name, n in value.items():
                total[key][name] = total[key].get(name, 0) + n
        else:
            total[key] += value


def failure_counts(report: dict[str, Any]) -> dict[str, int]:
    """The nonzero failure counts of a report (MuJoCo warnings by kind)."""
    found = {key: report[key] for key in FAILURE_KEYS if report[key]}
    found.update({f"mujoco_warning_{k}": n for k, n in report["mujoco_warnings"].items() if n})
    return found


MAX_WORKER_DEATHS = 3
"""Times a worker process may die (a crash inside MuJoCo, or killed from outside) before the soak gives up;
the jobs it held are rerun (they are seeded, so the counts do not change) and each death is a failure."""


def _run_jobs(jobs: list[dict[str, Any]], workers: int, seed: int, reset_prob: float, progress: bool):
    """Each job's counts, in job order, and the number of worker deaths survived."""
    results: dict[int, dict[str, Any]] = {}
    deaths = 0
    start = time.perf_counter()

    def done(i: int, counts: dict[str, Any]) -> None:
        results[i] = counts
        if progress:
            steps = sum(c["steps"] for c in results.values())
            print(
                f"soak: {len(results)}/{len(jobs)} jobs, {steps} steps, {time.perf_counter() - start:.0f} s",
                file=sys.stderr,
                flush=True,
            )

    if workers == 1:
        for i, job in enumerate(jobs):
            done(i, run_job(job, seed, reset_prob))
        return [results[i] for i in range(len(jobs))], deaths
    context = multiprocessing.get_context("spawn")
    while len(results) < len(jobs):
        pending = [i for i in range(len(jobs)) if i not in results]
        # ProcessPoolExecutor, not multiprocessing.Pool: a dead worker raises BrokenProcessPool instead of
        # leaving its job's result missing forever.
        pool = concurrent.futures.ProcessPoolExecutor(workers, mp_context=context)
        try:
            futures = {i: pool.submit(run_job, jobs[i], seed, reset_prob) for i in pending}
            for i in pending:
                done(i, futures[i].result())
        except concurrent.futures.process.BrokenProcessPool:
            deaths += 1
            for i in pending:  # keep whatever finished before the pool broke
                future = futures[i]
                if i not in results and future.done() and not future.exception():
                    results[i] = future.result()
            print(f"soak: a worker process died ({deaths} so far); rerunning its jobs", file=sys.stderr)
            if deaths > MAX_WORKER_DEATHS:
                raise RuntimeError(
                    f"soak: {deaths} worker processes died (a crash inside MuJoCo, or killed from outside)"
                ) from None
        except BaseException:  # Ctrl-C, SIGTERM, a bug: stop the workers now, drop the queued jobs
            for process in list(getattr(pool, "_processes", {}).values()):  # no public API before 3.14
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
    return [results[i] for i in range(len(jobs))], deaths


def soak(
    steps: int, workers: int, seed: int, reset_prob: float = 0.002, chunk: int = 10_000, progress: bool = False
) -> dict[str, Any]:
    """Run the soak (see the module docstring) and return the report."""
    jobs = plan(steps, chunk)
    conds = conditions()
    total = _zero_counts()
    per_condition = [_zero_counts() for _ in conds]
    start = time.perf_counter()
    results, deaths = _run_jobs(jobs, workers, seed, reset_prob, progress)
    for job, counts in zip(jobs, results, strict=True):  # merged in job order: independent of the workers
        _merge(total, counts)
        _merge(per_condition[job["condition"]], counts)
    total["worker_deaths"] = deaths
    wall = time.perf_counter() - start

    def finish(counts: dict[str, Any]) -> dict[str, Any]:
        clearance = counts["min_clearance_m"]
        counts["min_clearance_m"] = round(clearance, 4) if math.isfinite(clearance) else None
        return counts

    rows = []
    for cond, counts in zip(conds, per_condition, strict=True):
        finish(counts)
        rows.append(
            {
                **cond,
                **{k: counts[k] for k in ("steps", "episodes", "resets", *FAILURE_KEYS)},
                "warnings": sum(counts["mujoco_warnings"].values()),
                "terminations": counts["terminations"],
                "min_clearance_m": counts["min_clearance_m"],
            }
        )
    finish(total)
    report = {
        "benchmark": "soak",
        "config": {"steps": steps, "workers": workers, "seed": seed, "reset_prob": reset_prob, "chunk": chunk},
        **{k: v for k, v in total.items() if k not in ("exception_types", "exception_examples")},
        "exceptions_by_type": total["exception_types"],
        "exception_examples": total["exception_examples"],
        "failures": 0,
        "per_condition": rows,
        "wall_s": round(wall, 1),
        "steps_per_s": round(total["steps"] / wall, 1) if wall > 0 else None,
    }
    report["failures"] = sum(failure_counts(report).values())
    return report


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(prog="python -m benchmarks.soak", description=__doc__)
    parser.add_argument("--steps", type=positive_int, default=1_000_000, help="total env steps")
    parser.add_argument("--workers", type=positive_int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="seed of every job's env and actions")
    parser.add_argument("--reset-prob", type=float_range(0, 1), default=0.002, help="seeded-reset probability per step")
    parser.add_argument("--chunk", type=positive_int, default=10_000, help="most steps per job")
    parser.add_argument("--json", type=Path, default=None, metavar="OUT", help="also write the report to OUT")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    args = parser.parse_args(argv)
    if args.json is not None:
        try:
            check_output_file(args.json, "--json", args.force, suffixes=(".json",))
        except UsageError as err:
            fail(str(err))

    # SIGTERM (kill, nohup'ed runs) raises SystemExit, on which the soak terminates its workers.
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    try:
        report = soak(args.steps, args.workers, args.seed, args.reset_prob, args.chunk, progress=True)
    finally:
        signal.signal(signal.SIGTERM, previous)
    report = {
        "command": " ".join(["python -m benchmarks.soak", *(argv if argv is not None else sys.argv[1:])]),
        **report,
        "versions": versions(("mujoco", "numpy", "gymnasium")),
        "git_commit": git_commit(),
    }
    text = json.dumps(report, indent=1)
    print(text)
    if args.json is not None:
        write_json(args.json, report)
    failures = failure_counts(report)
    if failures:
        print(f"soak: FAILED: {failures} (see the JSON report)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
