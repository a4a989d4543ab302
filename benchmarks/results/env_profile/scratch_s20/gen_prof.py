"""Scratch (session 20): wall time of 5 terrain regenerations per preset, then their cProfile summary.

    PYTHONPATH=. python benchmarks/results/env_profile/scratch_s20/gen_prof.py
"""

import cProfile
import pstats
import time

import numpy as np

from terrains import generate, get_preset

for name in ["rock", "grass"]:
    preset = get_preset(name)
    rng = np.random.default_rng(0)
    specs = [preset.sample_spec(rng, friction=preset.friction_range[0]) for _ in range(6)]
    generate(specs[0])  # compile the kernels
    start = time.perf_counter()
    for spec in specs[1:]:
        generate(spec)
    print(name, specs[0].shape, round((time.perf_counter() - start) / 5 * 1e3, 1), "ms per regeneration")
    profile = cProfile.Profile()
    profile.enable()
    for spec in specs[1:]:
        generate(spec)
    profile.disable()
    pstats.Stats(profile).sort_stats("tottime").print_stats(8)
