"""Scratch record (not a project command): TD3 T1 - T2 on task a over the SK matrix's 100 episodes (reset
seeds 40,000..), paired. Run from the repository root with PYTHONPATH=."""

import json
from pathlib import Path

import numpy as np
import torch

import carol
from experiments.lunarlander.context import load_sources
from experiments.lunarlander.sources import evaluate_returns
from experiments.lunarlander.tasks import target_task

torch.set_num_threads(1)
sources = {s.name: s for s in load_sources(Path("policies/lunarlander"), "td3")}
returns = {
    name: np.array(evaluate_returns(sources[name].model, target_task("a"), "td3", 100, 40_000))
    for name in ("T1", "T2")
}
difference = carol.paired_difference(returns["T1"], returns["T2"])
print(json.dumps({
    "T1_mean": round(float(returns["T1"].mean()), 2),
    "T2_mean": round(float(returns["T2"].mean()), 2),
    "T1_solved": float((returns["T1"] >= 200).mean()),
    "T2_solved": float((returns["T2"] >= 200).mean()),
    "T1_minus_T2": str(difference),
    "T1_wins": int((returns["T1"] > returns["T2"]).sum()),
}))
