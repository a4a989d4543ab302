"""Scratch (session 28): session-27 (75e1948) vs new SWAE kernel: bitwise codes over footprints of
every preset (one patch per call and batched) and random patches, warm timing. Needs make_old.sh; run from the
repository root with PYTHONPATH=."""

import sys
import timeit

import numpy as np

sys.path.insert(0, "benchmarks/results/env_throughput/scratch_s28")
import inference_old as old

from offroad_sim.footprint import HeightmapSampler
from offroad_sim.terrain_code import inference as new
from terrains import generate, get_preset


def main():
    eo, en = old.load_shipped_encoder(), new.load_shipped_encoder()
    total = equal = 0
    for name in ["concrete", "grass", "rock"]:
        preset = get_preset(name)
        for seed in preset.seeds[:3]:
            spec = preset.spec(seed=seed)
            s = HeightmapSampler(generate(spec), spec.cell_size)
            rng = np.random.default_rng(seed)
            lim = s.half_extent
            P = s.footprints(
                rng.uniform(-lim[0], lim[0], 1000), rng.uniform(-lim[1], lim[1], 1000), rng.uniform(-4, 4, 1000)
            )
            a, b = eo.encode(P), en.encode(P)
            single = np.concatenate([en.encode(P[i : i + 1]) for i in range(0, 1000, 10)])
            equal += np.array_equal(a.view(np.uint32), b.view(np.uint32)) and np.array_equal(
                single.view(np.uint32), a[::10].view(np.uint32)
            )
            total += 1
    print("bitwise equal batches", equal, "/", total)
    noise = np.random.default_rng(5).normal(0, 0.3, (2000, 32, 32)).astype(np.float32)
    print("random patches equal", np.array_equal(eo.encode(noise).view(np.uint32), en.encode(noise).view(np.uint32)))
    x = noise[:1].reshape(1, -1).copy()
    out = np.empty((1, 16), np.float32)
    res = {}
    for label, e in (("old", eo), ("new", en), ("old", eo), ("new", en)):
        res.setdefault(label, []).append(
            round(min(timeit.repeat(lambda e=e: e.encode_into(x, out), number=5000, repeat=5)) / 5000 * 1e6, 2)
        )
    print("warm us per patch", res)


if __name__ == "__main__":
    main()
