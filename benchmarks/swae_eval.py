"""Env throughput before/after the SWAE: the BlockStats reduction vs the shipped SWAE encoder, as JSON.

    python -m benchmarks.swae_eval [--terrain grass] [--steps 3000] [--repeats 3]

Runs benchmarks.env_throughput.measure (same env, same random actions) alternately with
`BlockStatsEncoder()` (the pre-SWAE reduction) and with `offroad_sim.terrain_code.load_shipped_encoder()` (the env's
default), `repeats` times each, and reports the median ratio env steps/s over physics-limit steps/s of each
(alternating keeps machine-load drift fair). Also times the single-patch encode of both encoders (median of
5000 calls, microseconds).
"""

from __future__ import annotations

import json
import time

import numpy as np

import benchmarks.env_throughput as throughput
from offroad_sim.terrain_code import BlockStatsEncoder, load_shipped_encoder
from runkit.cli import positive_int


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
    parser = throughput.env_parser(__doc__, "env steps per measurement")
    parser.add_argument("--repeats", type=positive_int, default=3, help="measurements per encoder")
    args = parser.parse_args(argv)
    encoders = {"block_stats": BlockStatsEncoder(), "swae": load_shipped_encoder()}
    results: dict[str, list[dict]] = {name: [] for name in encoders}
    for _ in range(args.repeats):
        for name, encoder in encoders.items():
            results[name].append(throughput.measure(args.terrain, args.steps, args.seed, encoder))
    out = {
        name: {
            "encoder": runs[0]["encoder"],
            "ratio_median": float(np.median([r["ratio"] for r in runs])),
            "ratios": [r["ratio"] for r in runs],
            "env_steps_per_s": [r["env_steps_per_s"] for r in runs],
            "physics_limit_steps_per_s": [r["physics_limit_steps_per_s"] for r in runs],
        }
        for name, runs in results.items()
    }
    out["encode_single_patch_median_us"] = {name: encode_us(encoder) for name, encoder in encoders.items()}
    out.update(terrain=args.terrain, steps=args.steps, repeats=args.repeats)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
