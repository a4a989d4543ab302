"""PPO training throughput against the pure env rate of the same processes, printed as JSON.

    python -m benchmarks.train_throughput [--terrain grass] [--timesteps 16384] [--env-steps 3000]
        [--n-envs 1 2] [--seed 0] [--repeats 1] [--batch-size N]

For each `--n-envs` N:
- train_steps_per_s: env steps per second of `model.learn` with the training recipe
  (offroad_sim.training: PPOConfig, with --batch-size as its minibatch when given; make_vec_env, one torch
  thread), rollouts and updates
  included, evaluation and checkpoints excluded; timed after a first warm-up iteration (process start,
  the first compile of the numba kernels, the first rollout's resets).
- env_steps_per_s: N processes each stepping its own OffroadNav env with random actions, resets included,
  started together: the sum of their steps over the wall time (the limit training could reach). Measured
  right before and right after the training (env_before_steps_per_s, env_after_steps_per_s) and averaged,
  so that a linear drift of the machine's speed during the row (on a shared virtual machine up to 25 %
  between runs a minute apart, and 35 % inside one row) cancels to first order instead of
  landing in the ratio.
- efficiency = train / env rate.
- batch_size: each row's PPO minibatch; at the top, the --batch-size given (null: each row's recipe default,
  offroad_sim.training.config.default_minibatch, 512 at one env and 1024 at two).
Then speedup = train rate at the largest N / train rate at N = 1 (when 1 is among them), per repeat, and
the median of each rate and efficiency per N over the repeats.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time

import numpy as np

from offroad_sim.training.config import PPOConfig, minibatch_bounds
from terrains import PRESETS


def _env_worker(terrain: str, seed: int, steps: int, start, results) -> None:
    """Step one env `steps` times with random actions after `start` is set; put (steps, seconds)."""
    from offroad_sim.env import OffroadNavEnv

    env = OffroadNavEnv(terrain=terrain)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.step(actions[0])  # warm: the compiled kernels are loaded
    start.wait()
    began = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    results.put((steps, time.perf_counter() - began))


def env_rate(terrain: str, n_envs: int, steps: int, seed: int) -> float:
    """Summed env steps per second of `n_envs` processes stepping at the same time."""
    context = multiprocessing.get_context("spawn")
    start, results = context.Event(), context.Queue()
    workers = [context.Process(target=_env_worker, args=(terrain, seed + k, steps, start, results))
               for k in range(n_envs)]  # fmt: skip
    for worker in workers:
        worker.start()
    time.sleep(1.0)
    start.set()
    measured = [results.get() for _ in workers]
    for worker in workers:
        worker.join()
    return sum(n for n, _ in measured) / max(t for _, t in measured)


def train_rate(terrain: str, n_envs: int, timesteps: int, seed: int, batch_size: int | None = None) -> dict[str, float]:
    """Env steps per second of PPO training (warm-up iteration excluded), its update share and its minibatch;
    `batch_size` replaces the recipe's minibatch (None: the recipe's for `n_envs`)."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    from offroad_sim.training.config import TrainConfig
    from offroad_sim.training.loop import new_model
    from offroad_sim.training.vec_env import make_vec_env

    class Clock(BaseCallback):
        """Wall time of each rollout (collection) and of each update (between rollouts)."""

        def __init__(self) -> None:
            super().__init__()
            self.marks: list[tuple[str, float, int]] = []

        def _on_rollout_start(self) -> None:
            self.marks.append(("rollout_start", time.perf_counter(), self.num_timesteps))

        def _on_rollout_end(self) -> None:
            self.marks.append(("rollout_end", time.perf_counter(), self.num_timesteps))

        def _on_step(self) -> bool:
            return True

    torch.set_num_threads(1)
    ppo = PPOConfig(batch_size=batch_size)
    cfg = TrainConfig(terrain=terrain, timesteps=timesteps, seed=seed, n_envs=n_envs, ppo=ppo)
    model = new_model(cfg, make_vec_env(terrain, n_envs, seed))
    clock = Clock()
    try:
        model.learn(total_timesteps=timesteps, callback=clock, progress_bar=False)
        end = time.perf_counter()
    finally:
        model.get_env().close()
    starts = [(t, n) for kind, t, n in clock.marks if kind == "rollout_start"]
    ends = [(t, n) for kind, t, n in clock.marks if kind == "rollout_end"]
    if len(starts) < 2:
        raise SystemExit("--timesteps must cover at least two PPO iterations (n_steps x n_envs each)")
    (t0, n0), total_steps = starts[1], model.num_timesteps  # from the second iteration on
    rollout = sum(e - s for (s, _), (e, _) in zip(starts[1:], ends[1:], strict=True))
    elapsed = end - t0
    return {
        "train_steps_per_s": (total_steps - n0) / elapsed,
        "update_share": 1.0 - rollout / elapsed,
        "batch_size": cfg.ppo.batch_size,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    parser.add_argument("--terrain", choices=sorted(PRESETS), default="grass", help="terrain preset (default grass)")
    parser.add_argument("--timesteps", type=int, default=16384, help="PPO env steps per measurement (default 16384)")
    parser.add_argument("--env-steps", type=int, default=3000,
                        help="steps per process of the pure env rate (default 3000)")  # fmt: skip
    parser.add_argument("--n-envs", type=int, nargs="+", default=[1, 2], help="env process counts (default 1 2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of PPO and the envs (default 0)")
    parser.add_argument("--repeats", type=int, default=1, help="times the whole measurement runs (default 1)")
    parser.add_argument("--batch-size", type=int, default=None,
                        help="PPO minibatch size (default: the training recipe's)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.timesteps <= 0 or args.env_steps <= 0 or min(args.n_envs) <= 0 or args.repeats <= 0:
        parser.error("--timesteps, --env-steps, --n-envs and --repeats must be positive")
    low, high = minibatch_bounds(PPOConfig.n_steps, min(args.n_envs))
    if args.batch_size is not None and not low <= args.batch_size <= high:
        parser.error(f"--batch-size must lie in [{low}, {high}] (n_steps {PPOConfig.n_steps} x the smallest --n-envs)")
    np.random.seed(args.seed)
    rows = []
    for repeat in range(args.repeats):  # the whole sweep again: drift of the machine hits every count alike
        for n_envs in args.n_envs:
            before = env_rate(args.terrain, n_envs, args.env_steps, args.seed)
            train = train_rate(args.terrain, n_envs, args.timesteps, args.seed, args.batch_size)
            after = env_rate(args.terrain, n_envs, args.env_steps, args.seed)
            env_steps_per_s = (before + after) / 2
            rows.append({"repeat": repeat, "n_envs": n_envs, "env_before_steps_per_s": round(before, 1),
                         "env_after_steps_per_s": round(after, 1), "env_steps_per_s": round(env_steps_per_s, 1),
                         "train_steps_per_s": round(train["train_steps_per_s"], 1),
                         "update_share": round(train["update_share"], 3), "batch_size": train["batch_size"],
                         "efficiency": round(train["train_steps_per_s"] / env_steps_per_s, 3)})  # fmt: skip
    result: dict = {"terrain": args.terrain, "timesteps": args.timesteps, "cpu_count": multiprocessing.cpu_count(),
                    "batch_size": args.batch_size, "rows": rows}  # fmt: skip
    if 1 in args.n_envs and len(set(args.n_envs)) > 1:
        top = max(args.n_envs)
        rate = {(row["repeat"], row["n_envs"]): row["train_steps_per_s"] for row in rows}
        result["speedup"] = [round(rate[r, top] / rate[r, 1], 3) for r in range(args.repeats)]
    result["median"] = {
        n: {key: float(np.median([row[key] for row in rows if row["n_envs"] == n]))
            for key in ("train_steps_per_s", "env_steps_per_s", "efficiency")}
        for n in args.n_envs
    }  # fmt: skip
    print(json.dumps(result))


if __name__ == "__main__":
    main()
