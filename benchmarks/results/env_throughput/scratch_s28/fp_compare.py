"""Scratch (session 28): session-27 (75e1948) vs new footprint kernels: bitwise over random poses (on and
off the map) on every preset, and warm timing. Needs make_old.sh; run from the repository root with PYTHONPATH=. and
NUMBA_CACHE_DIR set to an empty folder (numba shows no assembly of cached code)."""

import re
import sys
import timeit

import numpy as np

sys.path.insert(0, "benchmarks/results/env_throughput/scratch_s28")
import footprint_old as old

from offroad_sim import footprint as new
from terrains import generate, get_preset


def main():
    fwd, lat = new.sample_offsets(new.FOOTPRINT)
    for name in ["concrete", "grass", "rock"]:
        preset = get_preset(name)
        for seed in preset.seeds[:3]:
            spec = preset.spec(seed=seed)
            h = generate(spec)
            so, sn = old.HeightmapSampler(h, spec.cell_size), new.HeightmapSampler(h, spec.cell_size)
            rng = np.random.default_rng(seed)
            lim = sn.half_extent + 2
            x, y, hd = rng.uniform(-lim[0], lim[0], 3000), rng.uniform(-lim[1], lim[1], 3000), rng.uniform(-4, 4, 3000)
            a, b = so.footprints(x, y, hd), sn.footprints(x, y, hd)
            px, py = rng.uniform(-lim[0], lim[0], 100000), rng.uniform(-lim[1], lim[1], 100000)
            ha, hb = so.height(px, py), sn.height(px, py)
            print(
                name,
                seed,
                h.shape,
                "footprints equal",
                np.array_equal(a.view(np.uint32), b.view(np.uint32)),
                "heights equal",
                np.array_equal(ha.view(np.uint64), hb.view(np.uint64)),
            )
    asm = new.footprint_of.inspect_asm(new.footprint_of.signatures[0])
    print("fma instructions:", len(re.findall(r"vfn?m(add|sub)", asm)), "zmm:", asm.count("zmm"))
    for name in ["grass", "rock"]:
        preset = get_preset(name)
        spec = preset.spec(seed=preset.seeds[0])
        h = generate(spec)
        out = np.empty(1024, np.float32)
        res = {}
        for mod in (old, new, old, new):
            s = mod.HeightmapSampler(h, spec.cell_size)
            t = (
                min(
                    timeit.repeat(
                        lambda mod=mod, s=s, out=out: mod.footprint_of(
                            s.flat, s.grid, 1.0, 2.0, 0.8, 0.6, fwd, lat, out
                        ),
                        number=5000,
                        repeat=5,
                    )
                )
                / 5000
                * 1e6
            )
            res.setdefault(mod.__name__, []).append(round(t, 2))
        print(name, "warm us per footprint", res)


if __name__ == "__main__":
    main()
