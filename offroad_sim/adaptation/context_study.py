"""Does the context read friction? The weights and errors of `benchmark context`, summarised over seeds."""

from __future__ import annotations

from collections import defaultdict
from typing import Any

import numpy as np
from scipy.stats import spearmanr

from carol import similarity_weights

SENSITIVITY_TEMPERATURES = (0.05, 0.1, 0.2, 0.4, 1.0)
"""Temperatures of the post-hoc sensitivity table (weights recomputed from the stored errors)."""


def temperature_sensitivity(rows: list[dict[str, Any]], temperatures=SENSITIVITY_TEMPERATURES) -> str:
    """Markdown: for each temperature, the 90% interval width over seeds of the highest-friction source's weight
    on every target and Spearman(friction, weight) on the seed means of the fixed-friction rock targets, with
    the weights recomputed from the stored errors (eq. 4 only: no new episode)."""
    frictions = rows[0]["source_frictions"]
    high = int(np.argmax(frictions))
    keys = sorted({(r["terrain"], r["friction"]) for r in rows}, key=lambda k: (k[0], k[1] if k[1] is not None else -1))
    head = "| T | " + " | ".join(f"{t} {'preset' if f is None else f}" for t, f in keys) + " | Spearman on rock |"
    lines = [head, "|---|" + "---|" * (len(keys) + 1)]
    for temperature in temperatures:
        cells, fixed = [], []
        for key in keys:
            w = np.array([similarity_weights(r["errors"], temperature)[high]
                          for r in rows if (r["terrain"], r["friction"]) == key])  # fmt: skip
            low, up = np.quantile(w, [0.05, 0.95])
            cells.append(f"{w.mean():.2f} (width {up - low:.2f})")
            if key[0] == "rock" and key[1] is not None:
                fixed.append((key[1], w.mean()))
        rho = spearmanr(*zip(*fixed, strict=True)).statistic if len(fixed) >= 3 else float("nan")
        lines.append(f"| {temperature} | " + " | ".join(cells) + f" | {rho:.3f} |")
    return "\n".join(lines)


def trials_cell(group: list[dict[str, Any]]) -> str:
    """The context trials a target's seeds used: `n` when all used the same, else `mean (min-max)`; '-' for
    files that did not record it."""
    trials = [g["trials"] for g in group if "trials" in g]
    if not trials:
        return "-"
    if min(trials) == max(trials):
        return str(trials[0])
    return f"{np.mean(trials):.0f} ({min(trials)}-{max(trials)})"


def context_summary(rows: list[dict[str, Any]]) -> str:
    """Markdown: per target, the context trials used, the weight of the highest-friction source (mean and 90%
    interval over context seeds), each source's normalised error (mean over seeds) and the matching source's
    (the nearest in friction; the larger of the two at a tie), then Spearman(friction, weight) over the
    fixed-friction rock targets, on the seed means and per seed."""
    names, frictions = rows[0]["sources"], rows[0]["source_frictions"]
    high = int(np.argmax(frictions))
    groups: dict[tuple[str, float | None], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[(row["terrain"], row["friction"])].append(row)
    lines = [
        f"| target | friction | seeds | trials | w {names[high]} mean | 90% interval | width | "
        + " | ".join(f"error {n}" for n in names) + " | matching error |",
        "|---|---|---|---|---|---|---|" + "---|" * len(names) + "---|",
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
            f"| {terrain} | {'preset' if friction is None else friction} | {len(group)} | {trials_cell(group)} | "
            f"{w.mean():.3f} | "
            f"[{low:.3f}, {up:.3f}] | {up - low:.3f} | " + " | ".join(f"{e:.3f}" for e in errors) + f" | {matching} |"
        )
        if terrain == "rock" and friction is not None:
            fixed.append((friction, float(w.mean())))
            for g in group:
                per_seed[g["seed"]].append((friction, g["weights"][high]))
    if len(fixed) >= 3:
        rho = spearmanr(*zip(*fixed, strict=True)).statistic
        seeds = [spearmanr(*zip(*v, strict=True)).statistic for v in per_seed.values() if len(v) == len(fixed)]
        lines += ["", f"Spearman(friction, w {names[high]}) on rock, seed means: {rho:.3f}; per seed: "
                      f"min {np.min(seeds):.3f}, median {np.median(seeds):.3f} over {len(seeds)} seeds."]  # fmt: skip
    n_dims = rows[0].get("target_dims")
    if n_dims:
        lines += ["", f"Errors are summed over the {n_dims} predicted dims (divide by {n_dims} for the error per dim: "
                      "1 per dim = as bad as predicting the mean change)."]  # fmt: skip
    lines += ["", "Post-hoc temperature sensitivity (the benchmark's T = 0.1 was fixed before these data):", "",
              temperature_sensitivity(rows)]  # fmt: skip
    return "\n".join(lines)
