"""SK: each source applied directly to targets, with its mean action and with actions sampled from its policy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

import carol
from experiments.carracing.sources import evaluate_returns, return_summary
from experiments.carracing.tasks import SOURCE_TASKS, target_friction


def source_row(job: tuple[Path, list[str], int, int]) -> dict[str, Any]:
    """One source's returns on every target (deterministic and sampled), ``episodes`` reset seeds seed..."""
    folder, targets, episodes, seed = job
    torch.set_num_threads(1)
    model = carol.load_source(folder).model
    row = {}
    for name in targets:
        friction = target_friction(name)
        row[name] = {mode: return_summary(evaluate_returns(model, friction, episodes, seed, mode == "deterministic"))
                     for mode in ("deterministic", "sampled")}  # fmt: skip
    return row


def format_sk(matrix: dict[str, dict[str, Any]]) -> str:
    """Markdown: per source and target, mean return with the mean action / with sampled actions."""
    targets = list(next(iter(matrix.values())))
    lines = ["| source | " + " | ".join(f"{t}: {target_friction(t):g}" for t in targets) + " |",
             "|---|" + "---|" * len(targets)]  # fmt: skip
    for source, row in matrix.items():
        cells = [f"{row[t]['deterministic']['mean']:.0f} / {row[t]['sampled']['mean']:.0f}" for t in targets]
        lines.append(f"| {source} ({SOURCE_TASKS[source]:g}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)
