"""The similarity weights over a sweep of targets (`python -m offroad_sim.context weights`), like the paper's
Tables II and III: one row per (terrain, friction, context seed), each a task of runkit.sweep seeded by its own
arguments alone, so the table does not depend on where or in which order the rows ran.

    from offroad_sim.adaptation.weights_table import WeightsQuery, weights_table

    rows = weights_table(WeightsQuery(terrains=("rock",), frictions=(0.4, 0.8)))
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from carol.similarity import Reduction
from offroad_sim.adaptation.benchmark import DEFAULT_BUDGET, ContextBudget
from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.adaptation.run import DEFAULT_SOURCES

DEFAULT_TERRAINS = ("grass", "rock")
DEFAULT_FRICTIONS = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
RowTask = tuple[tuple[Path, ...], str, float, int, ContextBudget, Reduction, float, bool]
"""A row's task: source folders, terrain, friction, context seed, budget, reduction, temperature, progress bar?"""


@functools.cache
def loaded_sources(folders: tuple[Path, ...]) -> list[Any]:
    """The loaded sources of `folders`, once per process (the tasks only read them)."""
    from offroad_sim.sources.loading import load_sources

    return load_sources(list(folders))


def weights_row(task: RowTask) -> dict[str, Any]:
    """A runkit.sweep task: the context weights of one target (terrain, friction) from context seed `seed`'s
    episodes of the context explorer under the budget (first batch, cap, width); the table row as a dict."""
    folders, terrain, friction, seed, (trials, max_trials, width), reduction, temperature, progress = task
    import torch

    from offroad_sim.adaptation.context import measure_context
    from offroad_sim.sources.context_data import context_explorer

    torch.set_num_threads(1)
    found = measure_context(
        loaded_sources(folders), terrain, friction, context_explorer(seed), trials, seed, max_trials=max_trials,
        width=width, reduction=reduction, temperature=temperature, desc=f"{terrain} {friction} seed {seed}",
        progress=progress,
    )  # fmt: skip
    return {"terrain": terrain, "friction": friction, "seed": seed, **found.to_dict()}


@dataclass(frozen=True)
class WeightsQuery:
    """What the table covers: the sources, every (terrain, friction, context seed), the context budget (first
    batch, cap, width) and eq. 3-4's reduction and temperature."""

    sources: tuple[Path, ...] = tuple(DEFAULT_SOURCES)
    terrains: tuple[str, ...] = DEFAULT_TERRAINS
    frictions: tuple[float, ...] = DEFAULT_FRICTIONS
    seeds: tuple[int, ...] = (0,)
    budget: ContextBudget = DEFAULT_BUDGET
    reduction: Reduction = AdaptConfig.reduction
    temperature: float = AdaptConfig.temperature


def weights_table(
    query: WeightsQuery = WeightsQuery(),
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    on_row: Callable[[int, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """The rows of every (terrain, friction, seed) of `query`, in that order (`on_row(index, row)` as each ends);
    progress bars only with one local worker."""
    from runkit.sweep import run_tasks

    progress = workers == 1 and backend == "local"
    q = query
    tasks = [(q.sources, terrain, friction, seed, q.budget, q.reduction, q.temperature, progress)
             for terrain in q.terrains for friction in q.frictions for seed in q.seeds]  # fmt: skip
    return run_tasks(weights_row, tasks, workers, on_row, backend, address)


def table_json(rows: list[dict[str, Any]], names: list[str], query: WeightsQuery) -> dict[str, Any]:
    """The table as `context weights --json` writes it."""
    trials, max_trials, width = query.budget
    return {"sources": names, "temperature": query.temperature, "reduction": query.reduction, "trials": trials,
            "max_trials": max_trials, "width": width, "explorer": "manoeuvres", "rows": rows}  # fmt: skip


def print_weights_table(
    query: WeightsQuery = WeightsQuery(), workers: int = 1, backend: str = "local", address: str | None = None
) -> dict[str, Any]:
    """`weights_table` printed on stdout as a Markdown table, each row once it and every row before it are done;
    returns the table as `table_json` writes it."""
    names = [s.name for s in loaded_sources(query.sources)]
    print("| target | friction | seed | trials | " + " | ".join(f"w {n}" for n in names) + " | 90% width |")
    print("|---|---|---|---|" + "---|" * len(names) + "---|")
    rows = weights_table(query, workers, backend, address, in_order(print_row))
    return table_json(rows, names, query)


def print_row(row: dict[str, Any]) -> None:
    """One row of the weights table on stdout."""
    print(f"| {row['terrain']} | {row['friction']:.2f} | {row['seed']} | {row['trials']} | "
          + " | ".join(f"{w:.3f}" for w in row["weights"]) + f" | {row['width']:.3f} |", flush=True)  # fmt: skip


def in_order(show: Callable[[dict[str, Any]], None]) -> Callable[[int, dict[str, Any]], None]:
    """An on_row callback that shows each row once it and every row before it are done (the table keeps the
    order of the tasks, whichever finishes first)."""
    finished: dict[int, dict[str, Any]] = {}
    shown = [0]

    def on_row(index: int, row: dict[str, Any]) -> None:
        finished[index] = row
        while shown[0] in finished:
            show(finished.pop(shown[0]))
            shown[0] += 1

    return on_row
