"""Scratch (session 22): the equal-weight mean-action ensemble of the four TD3 sources applied directly to the
study's targets, beside the best single source, on the study's final-evaluation episodes (reset seeds 30,000..,
500 steps). PD's actor loss, sum_i 0.25 ||a_i - a||^2, is minimised by that mean action.

Run: PYTHONPATH=. python benchmarks/results/lunarlander/scratch_s22/ensemble_sk.py [EPISODES]; then, from the saved
ensemble_sk.json, `... ensemble_sk.py paired` prints mean action - best source per target (carol.paired_difference
over the episodes).
"""

import json
import sys
from pathlib import Path

import numpy as np
import torch

import carol
from experiments.lunarlander.comparison import FINAL_EVAL_SEED, mean_return
from experiments.lunarlander.context import load_sources
from experiments.lunarlander.sources import return_summary
from experiments.lunarlander.tasks import target_task


class MeanAction:
    """predict() = the mean of the models' deterministic actions."""

    def __init__(self, models: list) -> None:
        self.models = models

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return np.mean([m.predict(obs, deterministic=True)[0] for m in self.models], axis=0), None


def paired() -> None:
    result = json.loads(Path(__file__).with_name("ensemble_sk.json").read_text())["result"]
    for target, rows in result.items():
        best = max((n for n in rows if n.startswith("T")), key=lambda n: rows[n]["mean"])
        print(target, best, carol.paired_difference(rows["mean of T1..T4"]["returns"], rows[best]["returns"]))


def main() -> None:
    if sys.argv[1:] == ["paired"]:
        return paired()
    torch.set_num_threads(1)
    episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    sources = load_sources(Path("policies/lunarlander"), "td3")
    policies = {"mean of T1..T4": MeanAction([s.model for s in sources]), **{s.name: s.model for s in sources}}
    result = {}
    for target in ["f", "i", "j"]:
        for name, policy in policies.items():
            returns = mean_return(policy, target_task(target), "td3", episodes, FINAL_EVAL_SEED)
            result.setdefault(target, {})[name] = {**return_summary(returns), "returns": [round(r, 2) for r in returns]}
            print(target, name, return_summary(returns), flush=True)
    out = Path(__file__).with_name("ensemble_sk.json")
    body = {"episodes": episodes, "reset_seeds": f"{FINAL_EVAL_SEED}..", "result": result}
    out.write_text(json.dumps(body, indent=1))


if __name__ == "__main__":
    main()
