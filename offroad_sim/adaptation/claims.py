"""The benchmark's numbers: per-seed metrics of every method, seed-level bootstrap CIs, paired differences and
the paper's claims C3 and C4 read from them.

Every metric is first averaged over one pipeline seed's evaluation episodes (the same reset seeds for every
method), then bootstrapped over seeds (carol.bootstrap_mean, carol.paired_difference).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from carol import Interval, bootstrap_mean, paired_difference, verdict
from offroad_sim.adaptation.methods import FRICTION_LINEAR
from offroad_sim.adaptation.pipeline import SeedResult

METRICS = ("success", "roll", "pitch", "time")
"""Success rate; mean |roll| and mean |pitch| over an episode's steps (degrees); time to the goal over the
successful episodes (seconds)."""


def seed_metric(run: SeedResult, method: str, metric: str) -> float:
    """`metric` of `method` over one seed's evaluation episodes (NaN: time without a success); `auc` is the mean
    on-policy success over the adaptation iterations of the first `iterations` (the same budget for all)."""
    episodes = run.results[method]
    if metric == "success":
        return float(np.mean([e.success for e in episodes]))
    if metric == "roll":
        return float(np.mean([e.mean_abs_roll for e in episodes]))
    if metric == "pitch":
        return float(np.mean([e.mean_abs_pitch for e in episodes]))
    if metric == "time":
        times = [e.time for e in episodes if e.success]
        return float(np.mean(times)) if times else math.nan
    if metric == "auc":
        rows = run.curves[method][: len(run.curves["CARoL"])]
        return float(np.nanmean([row["success"] for row in rows]))
    raise ValueError(f"unknown metric {metric!r}")


def per_seed(runs: list[SeedResult], method: str, metric: str) -> np.ndarray:
    """`seed_metric` for every run (one value per pipeline seed)."""
    return np.array([seed_metric(run, method, metric) for run in runs])


def interval(values: np.ndarray) -> Interval | None:
    """bootstrap_mean over the finite values (None when there are none)."""
    finite = values[np.isfinite(values)]
    return bootstrap_mean(finite) if len(finite) else None


def paired(runs: list[SeedResult], a: str, b: str, metric: str) -> Interval | None:
    """Paired difference a - b of `metric` over the seeds where both are finite (None when there are none)."""
    x, y = per_seed(runs, a, metric), per_seed(runs, b, metric)
    keep = np.isfinite(x) & np.isfinite(y)
    return paired_difference(x[keep], y[keep]) if keep.any() else None


def target_report(runs: list[SeedResult]) -> dict[str, Any]:
    """Everything the benchmark reports on one target: the weights, every method's metrics with CIs, the paired
    differences behind C3 and C4, and their verdicts."""
    names = list(runs[0].results)
    sk = [n for n in names if n.startswith("SK ")]
    best_sk = max(sk, key=lambda n: per_seed(runs, n, "success").mean())
    table = {
        name: {metric: _dict(interval(per_seed(runs, name, metric))) for metric in METRICS} for name in names
    }
    for name in runs[0].curves:
        table[name]["auc"] = _dict(interval(per_seed(runs, name, "auc")))
    weights = np.array([r.context.weights for r in runs])
    diffs: dict[str, Any] = {}
    long_lfs = [n for n in names if n.startswith("LfS x")]
    for other in [*sk, "PD", "LfS", *long_lfs, FRICTION_LINEAR]:
        if other in names:
            diffs[f"CARoL - {other}"] = {m: _dict(paired(runs, "CARoL", other, m)) for m in METRICS}
    diffs["CARoL - LfS"]["auc"] = _dict(paired(runs, "CARoL", "LfS", "auc"))
    c3 = {
        f"success vs {s}": verdict(paired(runs, "CARoL", s, "success"), True) for s in sk
    } | {f"{m} vs {s}": verdict(paired(runs, "CARoL", s, m), False) for s in sk for m in ("roll", "pitch")}
    c4 = {
        "auc vs LfS": verdict(paired(runs, "CARoL", "LfS", "auc"), True),
        "success vs PD": verdict(paired(runs, "CARoL", "PD", "success"), True),
    }
    return {
        "seeds": [r.seed for r in runs],
        "episodes_per_method_and_seed": len(runs[0].results[names[0]]),
        "weights": {
            "mean": weights.mean(axis=0).tolist(),
            "interval90": np.quantile(weights, [0.05, 0.95], axis=0).tolist(),
            "per_seed": weights.tolist(),
            "context_trials_per_seed": [r.context.trials for r in runs],
        },
        "best_sk": best_sk,
        "methods": table,
        "paired_differences": diffs,
        "claims": {"C3": c3, "C4": c4},
        "compute_s": float(sum(r.timings["total_s"] for r in runs)),
    }


def _dict(value: Interval | None) -> dict[str, float] | None:
    return None if value is None else value.to_dict()


def markdown(report: dict[str, Any], source_names: list[str]) -> str:
    """The report of one target as Markdown: weights, the method table, the paired differences, the claims."""
    w = report["weights"]
    lines = [
        f"Seeds {report['seeds']}, {report['episodes_per_method_and_seed']} evaluation episodes per method and "
        f"seed; compute {report['compute_s']:.0f} s.",
        "",
        "Weights (mean, 90% interval over seeds): "
        + ", ".join(
            f"{n} {m:.3f} [{lo:.3f}, {hi:.3f}]"
            for n, m, lo, hi in zip(source_names, w["mean"], w["interval90"][0], w["interval90"][1], strict=True)
        )
        + f"; context trials per seed {w['context_trials_per_seed']}",
        "",
        "| method | success | abs roll deg | abs pitch deg | time s (successes) | adaptation AUC |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in report["methods"].items():
        cells = [_cell(row[m], 1 if m in ("roll", "pitch", "time") else 2) for m in METRICS]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {_cell(row.get('auc'), 2)} |")
    lines += ["", "| paired difference | success | abs roll | abs pitch | time |", "|---|---|---|---|---|"]
    for name, row in report["paired_differences"].items():
        lines.append(f"| {name} | " + " | ".join(_cell(row[m], 2 if m == "success" else 1) for m in METRICS) + " |")
    auc = report["paired_differences"]["CARoL - LfS"].get("auc")
    lines += ["", f"CARoL - LfS adaptation AUC: {_cell(auc, 3)}.", ""]
    for claim, verdicts in report["claims"].items():
        lines.append(f"- {claim}: " + "; ".join(f"{k}: {v}" for k, v in verdicts.items()))
    return "\n".join(lines)


def _cell(value: dict[str, float] | None, digits: int) -> str:
    if value is None:
        return "n/a"
    return f"{value['mean']:.{digits}f} [{value['low']:.{digits}f}, {value['high']:.{digits}f}]"
