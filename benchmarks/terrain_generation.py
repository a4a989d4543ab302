"""Heightmap generation time per terrain kind (20 m x 20 m at the default 0.05 m cells), printed as JSON.

python -m benchmarks.terrain_generation [--repeats 10]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from terrains import GENERATORS, TerrainSpec, generate


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    parser.add_argument("--repeats", type=int, default=10, help="maps per kind (seeds 0..N-1), positive")
    args = parser.parse_args(argv)
    if args.repeats <= 0:
        parser.error("--repeats must be positive")
    report = {}
    for kind in GENERATORS:
        times = []
        for seed in range(args.repeats):
            spec = TerrainSpec(kind=kind, seed=seed)
            start = time.perf_counter()
            generate(spec)
            times.append(time.perf_counter() - start)
        report[kind] = {
            "shape": list(spec.shape),
            "median_ms": round(1000 * float(np.median(times)), 1),
            "max_ms": round(1000 * max(times), 1),
        }
    print(json.dumps(report))


if __name__ == "__main__":
    main()
