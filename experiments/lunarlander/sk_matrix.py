"""The SK matrix: each source applied directly to each target, in the sources' own 1000-step episodes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.base_class import BaseAlgorithm

import carol
from experiments.lunarlander.sources import SOURCE_EPISODE_STEPS, evaluate_returns, return_summary
from experiments.lunarlander.tasks import OWN_TARGET, SOURCE_TASKS, target_task

#: Reset seeds of the matrix's episodes: SK_SEED, SK_SEED + 1, ... on every target, for every source (paired),
#: apart from the model cards' 10,000.. and the adaptation's evaluations (20,000.., 30,000..).
SK_SEED = 40_000


def returns_on_targets(model: BaseAlgorithm, algorithm: str, targets: list[str], episodes: int, seed: int,
                       episode_steps: int = SOURCE_EPISODE_STEPS) -> dict[str, dict[str, float]]:
    """One source policy applied directly to each target: mean, std and solved fraction of ``episodes``
    deterministic episodes of ``episode_steps`` steps, reset seeds seed.. (the SK baseline)."""
    return {t: return_summary(evaluate_returns(model, target_task(t), algorithm, episodes, seed, episode_steps))
            for t in targets}  # fmt: skip


def source_row(job: tuple[Path, str, list[str], int]) -> dict[str, dict[str, float]]:
    """`returns_on_targets` for the source in a folder, in its own 1000-step episodes, reset seeds SK_SEED..
    (one job of the `sk` command)."""
    folder, algorithm, targets, episodes = job
    torch.set_num_threads(1)
    return returns_on_targets(carol.load_source(folder).model, algorithm, targets, episodes, SK_SEED)


def diagonal(matrix: dict[str, dict[str, dict[str, float]]]) -> dict[str, bool]:
    """For each source-task target a..d in the matrix (matrix[source][target]): does its own source have the
    highest mean return there?"""
    out = {}
    for target, own in OWN_TARGET.items():
        if own in matrix and all(target in row for row in matrix.values()):
            best = max(matrix, key=lambda s: matrix[s][target]["mean"])
            out[target] = best == own
    return out


def format_matrix(matrix: dict[str, dict[str, dict[str, float]]]) -> str:
    """Markdown: one row per target, one column per source: mean return (solved fraction); the best in bold."""
    sources = [s for s in SOURCE_TASKS if s in matrix]
    targets = list(next(iter(matrix.values())))
    lines = ["| target (g, F_w) | " + " | ".join(sources) + " |", "|---|" + "---|" * len(sources)]
    for target in targets:
        g, w = target_task(target)
        best = max(sources, key=lambda s: matrix[s][target]["mean"])
        cells = []
        for s in sources:
            cell = f"{matrix[s][target]['mean']:.0f} ({matrix[s][target]['solved_fraction']:.0%})"
            cells.append(f"**{cell}**" if s == best else cell)
        lines.append(f"| {target}: ({g:g}, {w:g}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary(matrix: dict[str, dict[str, dict[str, float]]], episodes: int) -> dict[str, Any]:
    """The JSON record: the matrix, the diagonal check and how it was measured."""
    return {"matrix": matrix, "own_source_best": diagonal(matrix), "episodes": episodes,
            "episode_steps": SOURCE_EPISODE_STEPS, "reset_seeds": f"{SK_SEED}..{SK_SEED + episodes - 1}"}
