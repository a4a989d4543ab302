"""Scratch (not a project command): benchmarks.train_throughput at --n-envs 2 with the recipe's minibatch
256 (today) against 512 and 1024, interleaved per repeat; the pure 2-process env rate measured right before
each training measurement."""
import json
import sys

import offroad_sim.training.config as cfgmod
from benchmarks.train_throughput import env_rate, train_rate


def main():
    base = cfgmod.TrainConfig
    rows = []
    for repeat in range(int(sys.argv[1]) if len(sys.argv) > 1 else 3):
        for batch in (256, 512, 1024):
            cfgmod.TrainConfig = lambda *a, _b=batch, **k: base(*a, **k, ppo=cfgmod.PPOConfig(batch_size=_b))
            env = env_rate("grass", 2, 6000, 0)
            tr = train_rate("grass", 2, 16384, 0)
            rate = tr["train_steps_per_s"]
            rows.append({"repeat": repeat, "batch": batch, "env": round(env), "train": round(rate),
                         "update_share": round(tr["update_share"], 3), "efficiency": round(rate / env, 3)})
            print(json.dumps(rows[-1]), flush=True)

if __name__ == '__main__':
    main()
