"""Scratch record (not a project command): on task a, over the SK matrix's 100 episodes (reset seeds 40,000..),
the uninterrupted session-25 T1 run (not shipped: source_trials/td3-zoo-papernet-gamma099-T1-seed1-400k-
uninterrupted) against the shipped T2 and the shipped T1, paired. Same evaluation as
scratch_s18/sk_a_paired.py. Run from the repository root with PYTHONPATH=."""

import json
from pathlib import Path

import numpy as np
import torch

import carol
from experiments.lunarlander.context import load_sources
from experiments.lunarlander.sources import evaluate_returns
from experiments.lunarlander.tasks import target_task

TRIAL = Path("benchmarks/results/lunarlander/source_trials/td3-zoo-papernet-gamma099-T1-seed1-400k-uninterrupted")



def main() -> None:
    torch.set_num_threads(1)
    shipped = {s.name: s.model for s in load_sources(Path("policies/lunarlander"), "td3")}
    models = {"T1 uninterrupted": carol.load_source(TRIAL / "source").model, "T1 shipped": shipped["T1"],
              "T2": shipped["T2"]}
    returns = {name: np.array(evaluate_returns(m, target_task("a"), "td3", 100, 40_000)) for name, m in models.items()}
    record = {name: {"mean": round(float(r.mean()), 2), "solved": float((r >= 200).mean())}
              for name, r in returns.items()}
    for other in ("T2", "T1 shipped"):
        record[f"T1 uninterrupted - {other}"] = str(carol.paired_difference(returns["T1 uninterrupted"],
                                                                           returns[other]))
    print(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
