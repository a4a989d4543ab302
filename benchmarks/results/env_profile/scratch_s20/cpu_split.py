"""Scratch (session 20): PPO at N >= 2 envs (the recipe, grass, 16384 steps). Per rollout: wall time on the
learner, CPU time (utime + stime from /proc) of each env worker and of the learner; per update: wall and learner CPU.

    PYTHONPATH=. python benchmarks/results/env_profile/scratch_s20/cpu_split.py 2
"""

import json
import os
import sys
import time

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from offroad_sim.training.config import PPOConfig, TrainConfig
from offroad_sim.training.loop import new_model
from offroad_sim.training.vec_env import make_vec_env

TICK = os.sysconf("SC_CLK_TCK")


def cpu(pid):
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


class Clock(BaseCallback):
    def __init__(self, pids):
        super().__init__()
        self.pids, self.marks = pids, []

    def _mark(self, kind):
        self.marks.append((kind, time.perf_counter(), [cpu(p) for p in self.pids], time.process_time()))

    def _on_rollout_start(self):
        self._mark("s")

    def _on_rollout_end(self):
        self._mark("e")

    def _on_step(self):
        return True


if __name__ == "__main__":
    torch.set_num_threads(1)
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    cfg = TrainConfig(terrain="grass", timesteps=16384, seed=0, n_envs=n, ppo=PPOConfig())
    venv = make_vec_env("grass", n, 0)
    pids = [p.pid for p in venv.processes]
    model = new_model(cfg, venv)
    clock = Clock(pids)
    model.learn(total_timesteps=16384, callback=clock)
    clock._mark("s")
    venv.close()
    m = clock.marks
    roll_wall = roll_cpu = upd_wall = upd_learner = roll_learner = 0.0
    per_worker = np.zeros(n)
    for k in range(2, len(m) - 1, 2):  # from the second rollout on: (s, e) pairs, then the next s
        (_, ts, cs, ls), (_, te, ce, le), (_, tn, cn, ln) = m[k], m[k + 1], m[k + 2]
        roll_wall += te - ts
        per_worker += np.array(ce) - np.array(cs)
        roll_learner += le - ls
        upd_wall += tn - te
        upd_learner += ln - le
    print(json.dumps({"n_envs": n, "rollout_wall_s": round(roll_wall, 2),
                      "worker_cpu_s": [round(x, 2) for x in per_worker],
                      "worker_busy_fraction": [round(x / roll_wall, 3) for x in per_worker],
                      "learner_cpu_in_rollouts_s": round(roll_learner, 2),
                      "update_wall_s": round(upd_wall, 2), "learner_cpu_in_updates_s": round(upd_learner, 2)}))
