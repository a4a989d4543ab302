"""Is PD's lead on the unnamed targets already in its sources? An equal-weight action average, not trained.

PD distils the four TD3 sources with equal weights (the paper's policy distillation baseline). This applies,
without any training, the policy whose action is the mean of the four sources' deterministic actions (the
minimiser of PD's equal-weight sum of squared action distances, carol.losses.action_divergence "mse"), beside each
source alone, on the study's targets, in the adaptation's 500-step episodes with the final evaluation's reset
seeds (FINAL_EVAL_SEED.., 50 episodes: the episodes of every run's `final`). A reading, not a project result.
Run from the repository root:
    PYTHONPATH=. .venv/bin/python benchmarks/results/lunarlander/scratch_s26/mixture_sk.py
"""

import json
from pathlib import Path

import numpy as np
import torch

from experiments.lunarlander.comparison import FINAL_EVAL_SEED, mean_return
from experiments.lunarlander.context import load_sources
from experiments.lunarlander.report import load_runs
from experiments.lunarlander.sources import return_summary
from experiments.lunarlander.tasks import target_task

TARGETS = ("f", "i", "j", "-7.5,5", "-11.5,5")
EPISODES = 50


class MeanAction:
    """A policy whose deterministic action is the weighted mean of the given models' deterministic actions."""

    def __init__(self, models: list, weights: list[float]) -> None:
        self.models, self.weights = models, np.asarray(weights, dtype=np.float64)

    def predict(self, obs, deterministic: bool = True):
        actions = np.stack([m.predict(obs, deterministic=True)[0] for m in self.models])
        return (self.weights[:, None] * actions).sum(axis=0).astype(np.float32), None


def main() -> None:
    torch.set_num_threads(1)
    sources = load_sources(Path("policies/lunarlander"), "td3")
    runs = load_runs(Path("benchmarks/results/lunarlander/study_td3"), "td3")
    for target in TARGETS:
        task = target_task(target)
        row = {s.name: return_summary(mean_return(s.model, task, "td3", EPISODES, FINAL_EVAL_SEED))["mean"]
               for s in sources}
        mix = MeanAction([s.model for s in sources], [0.25] * 4)
        row["mean action (equal weights)"] = return_summary(
            mean_return(mix, task, "td3", EPISODES, FINAL_EVAL_SEED))
        for method in ("PD", "CARoL"):
            finals = [r["final"]["mean"] for r in runs.get(target, {}).get(method, [])]
            row[f"{method} finals (seeds)"] = finals
        print(target, json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
