"""The SK matrix: each source applied directly to each target, in the sources' own 1000-step episodes."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.base_class import BaseAlgorithm

import carol
from experiments.lunarlander.sources import SOURCE_EPISODE_STEPS, evaluate_returns, return_summary
from experiments.lunarlander.tasks import OWN_TARGET, SOURCE_TASKS, target_task


def returns_on_targets(
    model: BaseAlgorithm,
    algorithm: str,
    targets: list[str],
    episodes: int,
    seed: int,
    episode_steps: int = SOURCE_EPISODE_STEPS,
) -> dict[str, dict[str, float]]:
    """One source policy applied directly to each target: mean, std and solved fraction of ``episodes``
    deterministic episodes of ``episode_steps`` steps, reset seeds seed.. (the SK baseline)."""
    return {t: return_summary(evaluate_returns(model, target_task(t), algorithm, episodes, seed, episode_steps))
            for t in targets}  # fmt: skip


def source_row(job: tuple[Path, str, list[str], int, int]) -> dict[str, list[float]]:
    """The episode returns of the source in a folder on each target, in its own 1000-step episodes, reset seeds
    seed.. on every target (one job of the `sk` command: folder, algorithm, targets, episodes, seed), with a
    line per target as it is done."""
    folder, algorithm, targets, episodes, seed = job
    torch.set_num_threads(1)
    model, returns = carol.load_source(folder).model, {}
    for target in targets:
        start = time.perf_counter()
        returns[target] = evaluate_returns(model, target_task(target), algorithm, episodes, seed)
        print(
            f"[sk {algorithm} {folder.name}] {target}: {episodes} episodes in {time.perf_counter() - start:.0f} s",
            flush=True,
        )
    return returns


def diagonal(matrix: dict[str, dict[str, dict[str, float]]]) -> dict[str, bool]:
    """For each source-task target a..d in the matrix (matrix[source][target]): does its own source have the
    highest mean return there?"""
    out = {}
    for target, own in OWN_TARGET.items():
        if own in matrix and all(target in row for row in matrix.values()):
            best = max(matrix, key=lambda s: matrix[s][target]["mean"])
            out[target] = best == own
    return out


def diagonal_margins(returns: dict[str, dict[str, list[float]]]) -> dict[str, dict[str, Any]]:
    """For each source-task target a..d in ``returns`` (returns[source][target], paired episodes): the paired
    difference own source - each other source (carol.paired_difference, 95 % bootstrap over episodes) and the
    row's verdict from carol.verdict of each difference: 'supported' when all three are, 'contradicted' when
    one is, otherwise 'undecided' (also below carol.MIN_SEEDS_FOR_VERDICT episodes)."""
    out: dict[str, dict[str, Any]] = {}
    for target, own in OWN_TARGET.items():
        if own not in returns or not all(target in row for row in returns.values()):
            continue
        diffs = {other: carol.paired_difference(returns[own][target], row[target])
                 for other, row in returns.items() if other != own}  # fmt: skip
        verdicts = {carol.verdict(d) for d in diffs.values()}
        verdict = (
            "supported" if verdicts == {"supported"} else "contradicted" if "contradicted" in verdicts else "undecided"
        )
        out[target] = {"own": own, "verdict": verdict, "minus": {o: d.to_dict() for o, d in diffs.items()}}
    return out


def format_margins(margins: dict[str, dict[str, Any]]) -> str:
    """One line per row a..d: own - other, mean [95 % interval], for each other source, and the verdict."""

    def interval(d: dict[str, float]) -> str:
        return f"{d['mean']:+.1f} [{d['low']:+.1f}, {d['high']:+.1f}]"

    return "\n".join(
        f"{t}: " + ", ".join(f"{m['own']} - {o} {interval(d)}" for o, d in m["minus"].items()) + f": {m['verdict']}"
        for t, m in margins.items()
    )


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


def summary(returns: dict[str, dict[str, list[float]]], episodes: int, seed: int) -> dict[str, Any]:
    """The JSON record of the per-episode ``returns`` (returns[source][target]): the matrix of summaries, the
    diagonal check, its paired margins and how it was measured."""
    matrix = {s: {t: return_summary(r) for t, r in row.items()} for s, row in returns.items()}
    return {
        "matrix": matrix,
        "own_source_best": diagonal(matrix),
        "diagonal_margins": diagonal_margins(returns),
        "episodes": episodes,
        "episode_steps": SOURCE_EPISODE_STEPS,
        "reset_seeds": f"{seed}..{seed + episodes - 1}",
    }
