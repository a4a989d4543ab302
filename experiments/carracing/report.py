"""Markdown tables of the CarRacing results: the shipped sources' cards and the weights table."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from experiments.carracing.context import format_weights
from experiments.carracing.tasks import SOURCE_TASKS
from experiments.lunarlander.cli_common import CARD_FILE

#: The paper's "well-trained SK": mean own-friction return over 20 fresh episodes at least this.
WELL_TRAINED = 600.0


def read_cards(root: Path) -> dict[str, dict[str, Any]]:
    """The model cards of the trained sources under ``root`` (missing ones left out)."""
    paths = {name: root / name / CARD_FILE for name in SOURCE_TASKS}
    return {name: json.loads(path.read_text()) for name, path in paths.items() if path.is_file()}


def sources_table(cards: dict[str, dict[str, Any]]) -> str:
    """Markdown: per source its friction, steps, wall time, own-friction return with the mean action and with
    sampled actions, each against the >= 600 bar, and its transition fit."""
    lines = ["| source | mu | PPO env steps | train wall time | own-friction return, mean action: mean +- std "
             f"[min, max] | sampled actions | >= {WELL_TRAINED:g} (mean / sampled) | transition val MSE (no change) |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, card in cards.items():
        r, fit = card["own_task_return"], card["transition_model"]
        q = card.get("own_task_return_sampled")
        sampled = "-" if q is None else f"{q['mean']:.1f} +- {q['std']:.1f} [{q['min']:.0f}, {q['max']:.0f}]"
        ok = " / ".join("-" if x is None else ("yes" if x["mean"] >= WELL_TRAINED else "no") for x in (r, q))
        lines.append(f"| {name} | {card['task']['road_friction']:g} | {card['final_steps']:,} | "
                     f"{card['train_seconds'] / 60:.0f} min | {r['mean']:.1f} +- {r['std']:.1f} [{r['min']:.0f}, "
                     f"{r['max']:.0f}] ({r['episodes']} episodes) | {sampled} | {ok} | {fit['val_mse_raw']:.3g} "
                     f"({fit['val_nochange_mse_raw']:.3g}) |")  # fmt: skip
    return "\n".join(lines)


def report(sources: Path, results: Path) -> str:
    """The sources table (if any source is trained) and the weights table (if weights.json exists)."""
    parts = []
    cards = read_cards(sources)
    if cards:
        parts.append(sources_table(cards))
    weights = results / "weights.json"
    if weights.is_file():
        parts.append(format_weights(json.loads(weights.read_text())))
    return "\n\n".join(parts)
