"""Env throughput with the default encoder vs the shipped SWAE encoder, and the SWAE's encode time, as JSON.

    python -m benchmarks.swae_eval [--terrain grass] [--steps 3000] [--repeats 3]

Runs benchmarks.env_throughput.measure (same env, same random actions) alternately with the env's current
default encoder and with `offroad_sim.swae.load_shipped_encoder()`, `repeats` times each, and reports the
median ratio env steps/s over physics-limit steps/s of each (alternating keeps machine-load drift fair).
Also times the single-patch encode of both encoders (median of 5000 calls, microseconds).
"""

from __future__ import annotations

import argparse
import functools
import json
import time

import numpy as np

import benchmarks.env_throughput as throughput
from offroad_sim.env import OffroadNavEnv
from offroad_sim.swae import load_shipped_encoder


def encode_us(encoder, repeats: int = 5000) -> float:
    patch = np.random.default_rng(0).normal(0, 0.1, (1, encoder.layout.rows, encoder.layout.cols)).astype(np.float32)
    for _ in range(200):
        encoder.encode(patch)
    samples = np.empty(repeats)
    for i in range(repeats):
        t = time.perf_counter()
        encoder.encode(patch)
        samples[i] = time.perf_counter() - t
    return round(float(np.median(samples)) * 1e6, 2)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--terrain", default="grass")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    swae = load_shipped_encoder()
    default = OffroadNavEnv(terrain=args.terrain).encoder
    results: dict[str, list[dict]] = {"default": [], "swae": []}
    for _ in range(args.repeats):
        for name, encoder in (("default", None), ("swae", swae)):
            throughput.OffroadNavEnv = (functools.partial(OffroadNavEnv, encoder=encoder) if encoder is not None
                                        else OffroadNavEnv)
            results[name].append(throughput.measure(args.terrain, args.steps, args.seed))
    throughput.OffroadNavEnv = OffroadNavEnv
    out = {
        name: {"encoder": runs[0]["encoder"], "ratio_median": float(np.median([r["ratio"] for r in runs])),
               "ratios": [r["ratio"] for r in runs],
               "env_steps_per_s": [r["env_steps_per_s"] for r in runs],
               "physics_limit_steps_per_s": [r["physics_limit_steps_per_s"] for r in runs]}
        for name, runs in results.items()
    }
    out["encode_single_patch_median_us"] = {"default": encode_us(default), "swae": encode_us(swae)}
    out.update(terrain=args.terrain, steps=args.steps, repeats=args.repeats)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
