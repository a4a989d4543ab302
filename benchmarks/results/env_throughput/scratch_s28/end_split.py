"""Scratch (session 28, not a project command): end_step split into its parts in the benchmark's loop (random
actions, resets untimed), a timer around each part; microseconds per step. Run from the repository root with
PYTHONPATH=."""

import json
import sys
import time

import mujoco

from offroad_sim.env import OffroadNavEnv


def main(terrain, steps=3000):
    env = OffroadNavEnv(terrain)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    t = dict(read_step=0.0, encode=0.0, read_obs_rest=0.0, info=0.0, end_total=0.0, begin=0.0)
    clock = time.perf_counter
    orig_info = env._info
    import offroad_sim.env as envmod

    orig_rs = envmod.read_step

    def rs(*a):
        s = clock()
        v = orig_rs(*a)
        t["read_step"] += clock() - s
        return v

    envmod.read_step = rs
    enc = env.encoder.encode_into

    def encode_into(p, o):
        s = clock()
        enc(p, o)
        t["encode"] += clock() - s

    env.encoder.encode_into = encode_into

    def info(*a, **k):
        s = clock()
        v = orig_info(*a, **k)
        t["info"] += clock() - s
        return v

    env._info = info
    for action in actions:
        s = clock()
        env.begin_step(action)
        t["begin"] += clock() - s
        mujoco.mj_step(env.model, env.data, nstep=env.n_substeps)
        s = clock()
        _, _, term, trunc, _ = env.end_step()
        t["end_total"] += clock() - s
        if term or trunc:
            env.reset()
    envmod.read_step = orig_rs
    out = {k: round(v / steps * 1e6, 2) for k, v in t.items()}
    out["end_python"] = round(out["end_total"] - out["read_step"] - out["encode"] - out["info"], 2)
    out["terrain"] = terrain
    print(json.dumps(out))


if __name__ == "__main__":
    for terrain in sys.argv[1:] or ["grass", "rock"]:
        main(terrain)
