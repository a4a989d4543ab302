"""Scratch (session 28, not a project command). Paired A/B of whole env steps: the session-27 env (env_old.py
and the other *_old.py beside this script, written by make_old.sh) and the working tree's env step the same
actions in lockstep, the order alternating every step; every step's observation, reward and
flags must be bitwise equal. Prints the mean step and reset time of each, microseconds per env step.

    PYTHONPATH=. python benchmarks/results/env_throughput/scratch_s28/ab_env.py grass rock [--steps 3000]
"""

import json
import sys
import time

sys.path.insert(0, "benchmarks/results/env_throughput/scratch_s28")
import env_old
import generators_old
import inference_old
import numpy as np

from offroad_sim.env import OffroadNavEnv

env_old.generate = generators_old.generate  # the session-27 generators too


def main(terrain, steps):
    envs = {
        "old": env_old.OffroadNavEnv(terrain, encoder=inference_old.load_shipped_encoder()),
        "new": OffroadNavEnv(terrain),
    }
    for e in envs.values():
        e.reset(seed=0)
        e.action_space.seed(0)
    actions = [envs["new"].action_space.sample() for _ in range(steps)]
    t = {k: 0.0 for k in envs}
    r = {k: 0.0 for k in envs}
    per_step = {k: np.empty(steps) for k in envs}
    clock = time.perf_counter
    for k, action in enumerate(actions):
        order = ("old", "new") if k % 2 == 0 else ("new", "old")
        out = {}
        for name in order:
            a = clock()
            out[name] = envs[name].step(action)
            dt = clock() - a
            t[name] += dt
            per_step[name][k] = dt
        (o1, r1, te1, tr1, _), (o2, r2, te2, tr2, _) = out["old"], out["new"]
        assert np.array_equal(o1.view(np.uint32), o2.view(np.uint32)) and r1 == r2 and te1 == te2 and tr1 == tr2, k
        if te1 or tr1:
            for name in order:
                a = clock()
                envs[name].reset()
                r[name] += clock() - a
    res = {f"{k}_step": round(v / steps * 1e6, 1) for k, v in t.items()}
    res.update({f"{k}_reset": round(v / steps * 1e6, 1) for k, v in r.items()})
    res["saving_us"] = round((t["old"] + r["old"] - t["new"] - r["new"]) / steps * 1e6, 1)
    d = (per_step["old"] - per_step["new"]) * 1e6
    res["step_saving_us"] = round(float(d.mean()), 2)
    res["step_saving_se"] = round(float(d.std() / np.sqrt(steps)), 2)
    res["step_saving_median"] = round(float(np.median(d)), 2)
    res["terrain"] = terrain
    print(json.dumps(res), flush=True)


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    steps = int(sys.argv[sys.argv.index("--steps") + 1]) if "--steps" in sys.argv else 3000
    for terrain in [a for a in args if not a.isdigit()] or ["grass", "rock"]:
        main(terrain, steps)
