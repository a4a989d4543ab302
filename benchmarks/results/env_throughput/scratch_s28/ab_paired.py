"""Scratch (session 28; needs make_old.sh; PYTHONPATH=.). Paired A/B of the observation readout right after
each step's physics: on each step one variant (alternating old-first / new-first) reads the observation first,
timed; the other then reads it untimed, and the two observations must be bitwise equal. Per env step,
microseconds (mean and median over steps of the timed first call)."""

import json
import sys
import time

sys.path.insert(0, "benchmarks/results/env_throughput/scratch_s28")
import inference_old
import numpy as np
import readout_old

from offroad_sim import constants as C
from offroad_sim import observation
from offroad_sim.env import OffroadNavEnv
from offroad_sim.readout import read_step as new_read_step
from offroad_sim.terrain_code.inference import load_shipped_encoder


def main(terrain, steps=3000):
    env = OffroadNavEnv(terrain)
    env.reset(seed=0)
    env.action_space.seed(0)
    variants = {
        "old": (readout_old.read_step, inference_old.load_shipped_encoder()),
        "new": (new_read_step, load_shipped_encoder()),
    }

    def read(name, obs):
        rs, enc = variants[name]
        d, s, (fwd, lat) = env.data, env._sampler, env._footprint_offsets
        a = time.perf_counter()
        rs(
            d.sensordata,
            d.qpos,
            d.qvel,
            env._root_z,
            C.TERRAIN_BASE_DEPTH,
            env.vehicle.kinematics_at,
            C.WHEEL_RADIUS,
            s.flat,
            s.grid,
            fwd,
            lat,
            env.config.v_max,
            observation.YAW_RATE_SCALE,
            env._proprioception,
            env._kinematics,
            env._patch,
            obs,
        )
        enc.encode_into(env._patch, obs[None, observation.TERRAIN_CODE])
        return time.perf_counter() - a

    t = {"old": [], "new": []}
    mismatches = 0
    for k in range(steps):
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        first, second = ("old", "new") if k % 2 == 0 else ("new", "old")
        o1, o2 = np.empty(23, np.float32), np.empty(23, np.float32)
        t[first].append(read(first, o1))
        read(second, o2)
        mismatches += not np.array_equal(o1[:16].view(np.uint32), o2[:16].view(np.uint32)) or not np.array_equal(
            o1[17:].view(np.uint32), o2[17:].view(np.uint32)
        )
        if term or trunc:
            env.reset()
    out = {k: round(float(np.mean(v)) * 1e6, 2) for k, v in t.items()}
    out.update(
        {k + "_median": round(float(np.median(v)) * 1e6, 2) for k, v in t.items()},
        mismatches=mismatches,
        terrain=terrain,
    )
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    for terrain in sys.argv[1:] or ["grass", "rock"]:
        main(terrain)
