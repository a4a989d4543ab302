"""Scratch record (not a project command): why Algorithm 2's CARoL trails LfS early on target f.

Trains CARoL and LfS on f (seed 0, the DQN study's settings) in 5k-step chunks; after each chunk, on 4,000
replay-buffer samples: the greedy action's agreement with the main source (T3)'s greedy action, the source's
action gap (its best minus second-best Q), the learner's absolute error against the CARoL target
y = r + gamma sum_i w_i max Q_i(s'), and the deterministic return over 10 episodes. Run from the repository
root with PYTHONPATH=.; the argument is the last step (default 30000).
"""

import json
import sys
from pathlib import Path

import numpy as np
import torch as th

from experiments.lunarlander.comparison import EVAL_SEED, RunSpec, build_learner, mean_return, method_weights
from experiments.lunarlander.context import load_sources
from experiments.lunarlander.settings import AdaptSettings
from experiments.lunarlander.tasks import target_task

th.set_num_threads(1)
record = json.loads(Path("benchmarks/results/lunarlander/study_dqn/results/dqn/f/CARoL/seed0.json").read_text())
settings = AdaptSettings(**record["settings"])
sources = load_sources(Path("policies/lunarlander"), "dqn")
context = record["weights"]
chunk, total = 5000, int(sys.argv[1]) if len(sys.argv) > 1 else 30000
models = {
    method: build_learner(RunSpec("dqn", "f", method, 0), sources, method_weights(method, context), settings)
    for method in ("CARoL", "LfS")
}
rng = np.random.default_rng(0)
weights = th.tensor(context, dtype=th.float32)
t3 = sources[2].model.q_net
for step in range(chunk, total + 1, chunk):
    row: dict = {"steps": step}
    for method, model in models.items():
        model.learn(chunk, reset_num_timesteps=False)
        buffer = model.replay_buffer
        n = buffer.buffer_size if buffer.full else buffer.size()
        idx = rng.integers(0, n, 4000)
        obs = th.tensor(buffer.observations[idx, 0], dtype=th.float32)
        next_obs = th.tensor(buffer.next_observations[idx, 0], dtype=th.float32)
        actions = th.tensor(buffer.actions[idx, 0], dtype=th.long).reshape(-1, 1)
        rewards = th.tensor(buffer.rewards[idx, 0], dtype=th.float32).reshape(-1, 1)
        dones = th.tensor(buffer.dones[idx, 0] * (1 - buffer.timeouts[idx, 0]), dtype=th.float32).reshape(-1, 1)
        with th.no_grad():
            q_source = t3(obs)
            top2 = q_source.topk(2, dim=1).values
            q_target = model.q_net(obs)
            next_q = th.stack([s.model.q_net(next_obs).max(1).values for s in sources], 1)
            y = rewards + (1 - dones) * settings.gamma * (next_q * weights).sum(1, keepdim=True)
            own_top2 = q_target.topk(2, dim=1).values
        episode_return = float(np.mean(mean_return(model, target_task("f"), "dqn", 10, EVAL_SEED)))
        row[method] = {
            "agree_T3": round((q_target.argmax(1) == q_source.argmax(1)).float().mean().item(), 3),
            "T3_gap_med": round((top2[:, 0] - top2[:, 1]).median().item(), 2),
            "gap_med": round((own_top2[:, 0] - own_top2[:, 1]).median().item(), 2),
            "abs_err_vs_carol_target_med": round((q_target.gather(1, actions) - y).abs().median().item(), 2),
            "y_med": round(y.median().item(), 1),
            "return10": round(episode_return, 1),
        }
    print(json.dumps(row), flush=True)
