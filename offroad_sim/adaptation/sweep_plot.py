"""The weight-sweep figure of the held-out benchmark: success against the fixed weight of the concrete source,
one line per target, CARoL's context weight marked and the trained-on-target ceiling dashed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from offroad_sim.adaptation.claims import Row, method_table, sweep_values

FIELD = "rock-field"
"""The target drawn in black: the preset's own friction draw."""


def sweep_curve(rows: list[Row], target: str) -> list[tuple[float, float, float]]:
    """(weight, mean success, standard error over pairs) of every sweep weight on `target`, by weight."""
    curve = []
    for weight, values in sorted(sweep_values(rows, target).items()):
        found = np.array(list(values.values()))
        error = float(found.std(ddof=1) / np.sqrt(len(found))) if len(found) > 1 else 0.0
        curve.append((weight, float(found.mean()), error))
    return curve


def plot_sweep(rows: list[Row], targets: list[str], path: Path) -> Path:
    """Write the sweep figure of `targets` (those with sweep rows) to PNG `path`: mean success +- one standard
    error over pipeline seeds per fixed weight, CARoL's mean (w, success) as a star, the ceiling's mean success
    as a dashed line, each in its target's colour (fixed frictions by viridis in `targets` order, FIELD black)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    drawn = [t for t in targets if sweep_curve(rows, t)]
    fixed = [t for t in drawn if t != FIELD]
    colours = dict(zip(fixed, plt.get_cmap("viridis")(np.linspace(0.0, 0.9, max(len(fixed), 1))), strict=False))
    for target in drawn:
        weights, means, errors = np.array(sweep_curve(rows, target)).T
        style: dict[str, Any] = {"color": colours.get(target, "black")}
        ax.errorbar(weights, means, yerr=errors, marker="o", markersize=3, capsize=2, label=target, **style)
        table = method_table(rows, target)
        carol = table.get("CARoL")
        if carol is not None and carol["success"] is not None and carol["weight_concrete"] is not None:
            ax.plot(carol["weight_concrete"], carol["success"]["mean"], marker="*", markersize=14,
                    markeredgecolor="white", linestyle="none", **style)  # fmt: skip
        ceiling = table.get("ceiling")
        if ceiling is not None and ceiling["success"] is not None:
            ax.axhline(ceiling["success"]["mean"], linestyle="--", linewidth=1, **style)
    ax.plot([], [], marker="*", markersize=12, color="grey", linestyle="none", label="CARoL (context weight)")
    ax.plot([], [], linestyle="--", color="grey", label="ceiling (trained on target)")
    ax.set_xlabel("fixed weight of the concrete source, w(concrete)")
    ax.set_ylabel("success rate (100 held-out episodes per seed)")
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.02, 1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2, loc="upper left")
    ax.set_title("Algorithm 1 with fixed weights on the rock field (mean +- s.e. over pipeline seeds)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
