"""Context weights (eqs. 3-4) of the LunarLander sources on every target, next to the paper's Table III."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

import carol
from carol.similarity import Reduction
from experiments.lunarlander.env import make_lunar_lander
from experiments.lunarlander.settings import CONTEXT_STEPS, REDUCTION, TEMPERATURES
from experiments.lunarlander.sources import continuous
from experiments.lunarlander.tasks import PAPER_WEIGHTS, SOURCE_TASKS, TARGET_TASKS, Task, target_task
from experiments.lunarlander.transitions import collect_airborne
from runkit.errors import UsageError


def load_sources(root: Path, algorithm: str) -> list[carol.Source]:
    """The four sources T1..T4 of ``algorithm`` under ``root`` (clear error naming a missing one)."""
    sources = []
    for name in SOURCE_TASKS:
        folder = root / algorithm / name
        if not (folder / "source.json").is_file():
            raise UsageError(
                f"no {algorithm} source {name} in {folder}; train it with "
                f"`python -m experiments.lunarlander sources --algorithm {algorithm}`"
            )
        sources.append(carol.load_source(folder))
    return sources


def target_context(task: Task, algorithm: str, steps: int, seed: int) -> carol.Transitions:
    """The free-flight transitions of ``steps`` uniform-random-action steps on the target (the 'few trajectories')."""
    return collect_airborne(make_lunar_lander(*task, continuous=continuous(algorithm)), steps, seed=seed)


def family_temperature(algorithm: str, temperature: float | None = None) -> float:
    """``temperature`` if given, else the family's calibrated TEMPERATURES entry."""
    return TEMPERATURES[algorithm] if temperature is None else temperature


def weights_table(
    sources: list[carol.Source],
    algorithm: str,
    *,
    steps: int = CONTEXT_STEPS,
    seed: int = 0,
    temperature: float | None = None,
    reduction: Reduction = REDUCTION,
    targets: list[str] | None = None,
) -> dict[str, dict[str, object]]:
    """Per target: task, prediction errors Y_i, weights w_i, the paper's weights and the top source; the
    temperature defaults to the family's TEMPERATURES entry."""
    temperature = family_temperature(algorithm, temperature)
    table: dict[str, dict[str, object]] = {}
    models = [s.transition_model for s in sources]
    if any(m is None for m in models):
        raise UsageError("every source needs a transition model (transition.pt) for the context weights")
    for name in targets or list(TARGET_TASKS):
        data = target_context(target_task(name), algorithm, steps, context_seed(name, seed))
        errors = carol.prediction_errors(models, data, reduction=reduction)  # type: ignore[arg-type]
        weights = carol.similarity_weights(errors, temperature)
        paper = PAPER_WEIGHTS.get(name)
        table[name] = {
            "task": list(target_task(name)),
            "errors": [round(float(e), 4) for e in errors],
            "weights": [float(w) for w in weights],
            "paper_weights": None if paper is None else list(paper),
            "top_source": sources[int(np.argmax(weights))].name,
            "paper_top_source": None if paper is None else list(SOURCE_TASKS)[int(np.argmax(paper))],
        }
    return table


def context_seed(name: str, seed: int) -> int:
    """The reset seed of context ``seed`` on target ``name``, the same in any subset of targets: its place in
    a..j, or for a written-out "g,F_w" target 10 + crc32(name) mod 100,000, plus 1,000,000 per context seed
    (so that no two (target, seed) pairs share one)."""
    order = list(TARGET_TASKS)
    offset = order.index(name) if name in TARGET_TASKS else len(order) + zlib.crc32(name.encode()) % 100_000
    return offset + 1_000_000 * seed


def format_weights_table(table: dict[str, dict[str, object]]) -> str:
    """Markdown: ours and the paper's weights side by side, one row per target."""
    names = list(SOURCE_TASKS)
    head = "| target (g, F_w) | " + " | ".join(names) + " | paper " + " / ".join(names) + " |"
    lines = [head, "|" + "---|" * (len(names) + 2)]
    for target, row in table.items():
        g, w = row["task"]  # type: ignore[misc]
        ours = " | ".join(f"{x:.2f}" for x in row["weights"])  # type: ignore[union-attr]
        paper = "-" if row["paper_weights"] is None else " / ".join(f"{x:.2f}" for x in row["paper_weights"])  # type: ignore[union-attr]
        lines.append(f"| {target}: ({g:g}, {w:g}) | {ours} | {paper} |")
    return "\n".join(lines)
