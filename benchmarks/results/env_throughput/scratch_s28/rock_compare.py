"""Scratch (session 28): session-27 (75e1948) vs new stamp_rocks, bitwise: float32 rock maps over 60
seeds, and float64 stamping on random grounds at three resolutions (with the generator state after); the
times include compilation. Needs make_old.sh; run from the repository root with PYTHONPATH=."""

import sys
import time

sys.path.insert(0, "benchmarks/results/env_throughput/scratch_s28")
import generators_old as old
import numpy as np

import terrains.generators as new
from terrains import get_preset


def main(n=60):
    preset = get_preset("rock")
    equal = 0
    t_old = t_new = 0.0
    seeds = list(preset.seeds[: n // 2]) + list(range(5000, 5000 + n // 2))
    for seed in seeds:
        spec = preset.spec(seed=seed)
        a0 = time.perf_counter()
        m_old = old.generate(spec)
        t_old += time.perf_counter() - a0
        a0 = time.perf_counter()
        m_new = new.generate(spec)
        t_new += time.perf_counter() - a0
        equal += np.array_equal(np.asarray(m_old).view(np.uint32), np.asarray(m_new).view(np.uint32))
    print(
        "rock maps bitwise equal",
        equal,
        "/",
        len(seeds),
        "ms per map old",
        round(t_old / len(seeds) * 1e3, 1),
        "new",
        round(t_new / len(seeds) * 1e3, 1),
    )
    # raw float64 stamping, with clear discs, on random grounds, also at other resolutions
    eq64 = 0
    total = 0
    for res, size in ((0.05, 20.0), (0.025, 20.0), (0.1, 14.0)):
        spec = (
            preset.spec(seed=1).replace(cell_size=res, size_x=size, size_y=size)
            if hasattr(preset.spec(seed=1), "replace")
            else None
        )
        for seed in range(10):
            g = np.random.default_rng(seed).normal(0, 0.05, spec.shape)
            h1, h2 = g.copy(), g.copy()
            r1, r2 = np.random.default_rng(seed), np.random.default_rng(seed)
            for fn, h, r in ((old.stamp_rocks, h1, r1), (new.stamp_rocks, h2, r2)):
                fn(spec, r, h, 300, (0.1, 1.0), (0.05, 0.5), ((-6.0, 0.0, 0.5), (6.0, 0.0, 0.5)))
                fn(spec, r, h, 40, (0.5, 3.0), (0.2, 0.8))
            eq64 += np.array_equal(h1.view(np.uint64), h2.view(np.uint64)) and r1.random() == r2.random()
            total += 1
    print("float64 stamping bitwise equal (and rng state)", eq64, "/", total)


def warm_times(maps: int = 12) -> None:
    """Median ms per rock map of each generator, after one warm-up map each (numba compiled), alternating."""
    preset = get_preset("rock")
    specs = [preset.spec(seed=s) for s in preset.seeds[:maps]]
    old.generate(specs[0])
    new.generate(specs[0])
    for module in (old, new, old, new):
        times = []
        for spec in specs[1:]:
            start = time.perf_counter()
            module.generate(spec)
            times.append(time.perf_counter() - start)
        print(module.__name__, "median ms per warm map", round(float(np.median(times)) * 1e3, 1))


if __name__ == "__main__":
    main()
    warm_times()
