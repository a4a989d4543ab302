"""Does the context read friction? The weights and errors of `benchmark context`, summarised over seeds."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np
from scipy.stats import spearmanr


def context_summary(rows: list[dict[str, Any]]) -> str:
    """Markdown: per target, the weight of the highest-friction source (mean and 90% interval over context
    seeds), each source's normalised error (mean over seeds) and the matching source's (the nearest in
    friction; the larger of the two at a tie), then Spearman(friction, weight) over the fixed-friction rock
    targets, on the seed means and per seed."""
    names, frictions = rows[0]["sources"], rows[0]["source_frictions"]
    high = int(np.argmax(frictions))
    groups: dict[tuple[str, float | None], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[(row["terrain"], row["friction"])].append(row)
    lines = [
        f"| target | friction | seeds | w {names[high]} mean | 90% interval | width | "
        + " | ".join(f"error {n}" for n in names) + " | matching error |",
        "|---|---|---|---|---|---|" + "---|" * len(names) + "---|",
    ]  # fmt: skip
    fixed: list[tuple[float, float]] = []
    per_seed: dict[int, list[tuple[float, float]]] = defaultdict(list)
    for (terrain, friction), group in groups.items():
        w = np.array([g["weights"][high] for g in group])
        errors = np.array([g["errors"] for g in group]).mean(axis=0)
        low, up = np.quantile(w, [0.05, 0.95])
        if friction is None:
            matching = "-"
        else:
            distance = np.abs(np.asarray(frictions) - friction)
            matching = f"{errors[np.isclose(distance, distance.min())].max():.3f}"
        lines.append(
            f"| {terrain} | {'preset' if friction is None else friction} | {len(group)} | {w.mean():.3f} | "
            f"[{low:.3f}, {up:.3f}] | {up - low:.3f} | " + " | ".join(f"{e:.3f}" for e in errors) + f" | {matching} |"
        )
        if terrain == "rock" and friction is not None:
            fixed.append((friction, float(w.mean())))
            for g in group:
                per_seed[g["seed"]].append((friction, g["weights"][high]))
    if len(fixed) >= 3:
        rho = spearmanr(*zip(*fixed)).statistic
        seeds = [spearmanr(*zip(*v)).statistic for v in per_seed.values() if len(v) == len(fixed)]
        lines += ["", f"Spearman(friction, w {names[high]}) on rock, seed means: {rho:.3f}; per seed: "
                      f"min {np.min(seeds):.3f}, median {np.median(seeds):.3f} over {len(seeds)} seeds."]  # fmt: skip
    return "\n".join(lines)
