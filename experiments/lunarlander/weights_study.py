"""The context weights over many context seeds: each weight's bootstrap interval, the temperature chosen on
held-out calibration tasks, and how the weights of the source tasks depend on the temperature."""

from __future__ import annotations

from typing import Any

import numpy as np

import carol
from carol.similarity import Reduction
from experiments.lunarlander.context import context_seed, target_context
from experiments.lunarlander.tasks import OWN_TARGET, SOURCE_TASKS, target_task

#: Held-out calibration tasks (none is a named target a..j), two next to each source task: 0.5 off in gravity
#: (once towards the sources' centre, once away) and 1 off in wind (towards the centre; away only for T3 and T4,
#: since wind stays >= 0). That is a tenth of the spacing between the sources, so the nearest source is never in
#: doubt.
CALIBRATION_TASKS: dict[str, str] = {
    "-5.5,1": "T1", "-4.5,1": "T1",
    "-9.5,1": "T2", "-10.5,1": "T2",
    "-5.5,9": "T3", "-4.5,11": "T3",
    "-9.5,9": "T4", "-10.5,11": "T4",
}  # fmt: skip
#: Temperatures `choose_temperature` picks from (log-spaced).
TEMPERATURE_GRID = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
#: The own-source weight a calibration task must give its nearest source (mean over context seeds).
OWN_WEIGHT = 0.9
#: Temperatures of the sensitivity table.
SENSITIVITY_TEMPERATURES = (0.02, 0.05, 0.1, 0.2, 1.0)


def collect_errors(
    sources: list[carol.Source],
    algorithm: str,
    targets: list[str],
    seeds: list[int],
    *,
    steps: int,
    reduction: Reduction,
) -> dict[str, dict[str, list[list[float]]]]:
    """Per target, per context seed: each source's error Y_i in two forms from the same context, ``"errors"``
    (`reduction` in the normalised space, the form the weights use) and ``"paper_errors"`` (eq. 3 as written:
    summed over samples, raw units; eq. 4 as written then takes T = 1)."""
    models = [s.transition_model for s in sources]
    out: dict[str, dict[str, list[list[float]]]] = {}
    for name in targets:
        rows: dict[str, list[list[float]]] = {"errors": [], "paper_errors": []}
        for seed in seeds:
            data = target_context(target_task(name), algorithm, steps, context_seed(name, seed))
            rows["errors"].append(carol.prediction_errors(models, data, reduction=reduction).tolist())  # type: ignore[arg-type]
            rows["paper_errors"].append(
                carol.prediction_errors(models, data, reduction="sum", space="raw").tolist()  # type: ignore[arg-type]
            )
        out[name] = rows
    return out


def seed_weights(errors: list[list[float]], temperature: float) -> np.ndarray:
    """Eq. 4 on each context seed's errors: shape (seeds, sources)."""
    return np.array([carol.similarity_weights(e, temperature) for e in errors])


def weight_intervals(errors: list[list[float]], temperature: float) -> list[carol.Interval]:
    """Each source's weight: the mean over context seeds with its 95% seed-bootstrap interval."""
    w = seed_weights(errors, temperature)
    return [carol.bootstrap_mean(w[:, i]) for i in range(w.shape[1])]


def own_weight(errors: list[list[float]], source: str, temperature: float) -> carol.Interval:
    """The weight of source ``source`` (T1..T4) over the context seeds, with its bootstrap interval."""
    return weight_intervals(errors, temperature)[list(SOURCE_TASKS).index(source)]


def choose_temperature(calibration: dict[str, dict[str, list[list[float]]]]) -> float | None:
    """The rule, stated before the targets' weights were looked at: the largest temperature of TEMPERATURE_GRID
    at which every calibration task gives its nearest source a mean weight of at least OWN_WEIGHT (the softest
    weighting that still tells a source task's neighbours apart); None if no temperature of the grid does."""
    for temperature in sorted(TEMPERATURE_GRID, reverse=True):
        if all(own_weight(calibration[t]["errors"], s, temperature).mean >= OWN_WEIGHT
               for t, s in CALIBRATION_TASKS.items()):  # fmt: skip
            return temperature
    return None


def calibration_table(calibration: dict[str, dict[str, list[list[float]]]]) -> str:
    """Markdown: the nearest source's mean weight on every calibration task at each grid temperature."""
    head = "| T | " + " | ".join(f"{t} ({s})" for t, s in CALIBRATION_TASKS.items()) + f" | all >= {OWN_WEIGHT} |"
    lines = [head, "|---|" + "---|" * (len(CALIBRATION_TASKS) + 1)]
    for temperature in TEMPERATURE_GRID:
        means = [own_weight(calibration[t]["errors"], s, temperature).mean for t, s in CALIBRATION_TASKS.items()]
        ok = "yes" if min(means) >= OWN_WEIGHT else "no"
        lines.append(f"| {temperature:g} | " + " | ".join(f"{m:.2f}" for m in means) + f" | {ok} |")
    return "\n".join(lines)


def sensitivity_table(source_rows: dict[str, dict[str, list[list[float]]]]) -> str:
    """Markdown: on each source task (a..d), its own source's weight, mean [95% bootstrap interval] over the
    context seeds, at each temperature of SENSITIVITY_TEMPERATURES and for eqs. 3-4 as written."""
    head = "| weights | " + " | ".join(f"{t} (own {s})" for t, s in OWN_TARGET.items()) + " |"
    lines = [head, "|---|" + "---|" * len(OWN_TARGET)]

    def row(label: str, key: str, temperature: float) -> str:
        cells = [own_weight(source_rows[t][key], s, temperature) for t, s in OWN_TARGET.items()]
        return f"| {label} | " + " | ".join(f"{c.mean:.2f} [{c.low:.2f}, {c.high:.2f}]" for c in cells) + " |"

    lines += [row(f"T = {t:g}", "errors", t) for t in SENSITIVITY_TEMPERATURES]
    lines.append(row("eq. 3 as written (sum, raw units), T = 1", "paper_errors", 1.0))
    return "\n".join(lines)


def weights_summary(rows: dict[str, dict[str, list[list[float]]]], temperature: float) -> dict[str, Any]:
    """Per target: each source's weight over the context seeds (mean, 95% interval) at ``temperature``."""
    names = list(SOURCE_TASKS)
    return {
        target: {
            "task": list(target_task(target)),
            "seeds": len(r["errors"]),
            "weights": {n: i.to_dict() for n, i in zip(names, weight_intervals(r["errors"], temperature), strict=True)},
        }
        for target, r in rows.items()
    }


def format_weights_summary(summary: dict[str, Any]) -> str:
    """Markdown: one row per target, each source's mean weight [95% interval over context seeds]."""
    names = list(SOURCE_TASKS)
    lines = ["| target (g, F_w) | seeds | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
    for target, row in summary.items():
        g, w = row["task"]
        cells = [row["weights"][n] for n in names]
        lines.append(
            f"| {target}: ({g:g}, {w:g}) | {row['seeds']} | "
            + " | ".join(f"{c['mean']:.2f} [{c['low']:.2f}, {c['high']:.2f}]" for c in cells)
            + " |"
        )
    return "\n".join(lines)
