"""The weight-sweep figure of the held-out benchmark: success against the fixed weight of the concrete source,
one line per target, CARoL's context weight marked and the trained-on-target ceiling dashed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from offroad_sim.adaptation.claims import Row, on_pairs, sweep_values

FIELD = "rock-field"
"""The target drawn in black: the preset's own friction draw."""


def sweep_curve(rows: list[Row], target: str) -> list[tuple[float, float, float]]:
    """(weight, mean success, standard error over pairs; NaN for one pair) of every sweep weight on `target`,
    by weight, on the pairs every weight has (sweep_values)."""
    curve = []
    for weight, values in sorted(sweep_values(rows, target).items()):
        found = np.array(list(values.values()))
        error = float(found.std(ddof=1) / np.sqrt(len(found))) if len(found) > 1 else float("nan")
        curve.append((weight, float(found.mean()), error))
    return curve


def plot_sweep(rows: list[Row], targets: list[str], path: Path) -> Path:
    """Write the sweep figure of those of `targets` with sweep rows to PNG `path`: mean success +- one standard
    error over the sweep's pairs per fixed weight; on the same pairs CARoL's mean (w, success) as a star and
    the ceiling's mean success as a dashed line; each in its target's colour (fixed frictions by viridis in
    `targets` order, FIELD black). ValueError when no target has sweep rows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    drawn = [t for t in targets if sweep_values(rows, t)]
    if not drawn:
        raise ValueError("no sweep rows (fixed w=...) to draw")
    fixed = [t for t in drawn if t != FIELD]
    colours: dict[str, Any] = dict(zip(fixed, plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(fixed))), strict=True))
    episodes = sorted({r["episodes"] for r in rows if r["method"].startswith("fixed w=")})
    fig, ax = plt.subplots(figsize=(8, 5))
    for target in drawn:
        weights, means, errors = np.array(sweep_curve(rows, target)).T
        style: dict[str, Any] = {"color": colours.get(target, "black")}
        ax.errorbar(weights, means, yerr=errors, marker="o", markersize=3, capsize=2, label=target, **style)
        pairs = set(next(iter(sweep_values(rows, target).values())))
        carol, ceiling = (on_pairs(rows, target, m, pairs) for m in ("CARoL", "ceiling"))
        if carol is not None and carol[1] is not None:
            ax.plot(carol[1], carol[0], marker="*", markersize=14, markeredgecolor="white", linestyle="none", **style)
        if ceiling is not None:
            ax.axhline(ceiling[0], linestyle="--", linewidth=1, **style)
    ax.plot([], [], marker="*", markersize=12, color="grey", linestyle="none", label="CARoL (context weight)")
    ax.plot([], [], linestyle="--", color="grey", label="ceiling (trained on target)")
    ax.set_xlabel("fixed weight of the concrete source, w(concrete)")
    per_pair = "/".join(map(str, episodes))
    ax.set_ylabel(f"success rate ({per_pair} held-out episodes per pair)")
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2, loc="upper left")
    ax.set_title("Algorithm 1 with fixed weights, per target (mean +- s.e. over pairs)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
