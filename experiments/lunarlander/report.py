"""Summary tables and reward-curve figures of a LunarLander comparison folder."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

import carol
from experiments.figures import label_panel, panel_grid, save_grid
from experiments.lunarlander.comparison import METHODS, RESULTS_FOLDER
from experiments.lunarlander.tasks import in_source_hull, ordered_targets, target_task

COLORS = {"CARoL": "tab:red", "CARoL+": "tab:purple", "PD": "tab:green", "LfS": "tab:blue", "MAML": "tab:orange"}


def load_runs(out: Path, algorithm: str) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """{target: {method: [run records sorted by seed]}} of every finished run under ``out``."""
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for path in sorted((out / RESULTS_FOLDER / algorithm).glob("*/*/seed*.json")):
        record = json.loads(path.read_text())
        runs.setdefault(record["target"], {}).setdefault(record["method"], []).append(record)
    for by_method in runs.values():
        for records in by_method.values():
            records.sort(key=lambda r: r["seed"])
    return runs


def curve_matrix(records: list[dict[str, Any]]) -> tuple[np.ndarray, np.ndarray]:
    """(steps, returns[seed, checkpoint]) over the checkpoints every run of a method shares."""
    n = min(len(r["curve"]) for r in records)
    steps = np.array([s for s, _ in records[0]["curve"][:n]])
    return steps, np.array([[v for _, v in r["curve"][:n]] for r in records])


def per_seed(records: list[dict[str, Any]], metric: str, checkpoints: int | None = None) -> dict[int, float]:
    """{seed: value} of one method's runs. ``final``: the mean return of the final evaluation; ``auc``: the
    area under the evaluation curve as its mean return over the first ``checkpoints`` evaluations (default:
    those every run shares), the same evaluation episode seeds at every point for every method."""
    if metric == "final":
        return {r["seed"]: float(r["final"]["mean"]) for r in records}
    if metric == "auc":
        n = checkpoints or min(len(r["curve"]) for r in records)
        return {r["seed"]: float(np.mean([v for _, v in r["curve"][:n]])) for r in records}
    raise ValueError(f"unknown metric {metric!r}")


#: The paired differences reported on every target: (method a, method b); each for both metrics.
PAIRS = (("CARoL", "LfS"), ("CARoL+", "LfS"), ("CARoL", "PD"), ("CARoL", "MAML"), ("CARoL+", "CARoL"))
METRICS = ("auc", "final")


def paired(by_method: dict[str, list[dict[str, Any]]], a: str, b: str, metric: str) -> carol.Interval | None:
    """Seed-bootstrap interval of a - b over the seeds both methods ran (None when they share none)."""
    if a not in by_method or b not in by_method:
        return None
    n = min(len(r["curve"]) for r in by_method[a] + by_method[b])
    x, y = per_seed(by_method[a], metric, n), per_seed(by_method[b], metric, n)
    seeds = sorted(set(x) & set(y))
    if not seeds:
        return None
    return carol.paired_difference([x[s] for s in seeds], [y[s] for s in seeds])


def steps_to_reach(steps: np.ndarray, mean_curve: np.ndarray, level: float) -> int | None:
    """First checkpoint (env steps) where the seed-mean evaluation return reaches ``level``; None if never."""
    hit = np.nonzero(mean_curve >= level)[0]
    return int(steps[hit[0]]) if hit.size else None


def sk_level(best_sk: float, tolerance: float = 0.2) -> float:
    """The return that counts as 'reached the best source': within ``tolerance`` x |best SK| below it."""
    return best_sk - tolerance * abs(best_sk)


def summarise(runs: dict[str, dict[str, list[dict[str, Any]]]], sk: dict[str, Any]) -> dict[str, Any]:
    """Per target and method: seeds, final return and area under the curve (mean with its 95% seed-bootstrap
    interval; the final's std over seeds), env steps until the seed-mean curve reaches :func:`sk_level` of the
    best SK; the paired differences of :data:`PAIRS` and the claims read from them."""
    summary: dict[str, Any] = {}
    for target in ordered_targets(runs):
        best_sk = max(v["mean"] for v in sk[target].values()) if target in sk else None
        level = None if best_sk is None else sk_level(best_sk)
        rows: dict[str, Any] = {}
        for method in [m for m in METHODS if m in runs[target]]:
            records = runs[target][method]
            steps, curves = curve_matrix(records)
            finals = np.array(list(per_seed(records, "final").values()))
            rows[method] = {
                "seeds": [r["seed"] for r in records],
                "final": _rounded(carol.bootstrap_mean(finals)),
                "final_std": round(float(finals.std()), 1),
                "auc": _rounded(carol.bootstrap_mean(curves.mean(axis=1))),
                "steps_to_level": None if level is None else steps_to_reach(steps, curves.mean(0), level),
            }
        differences = {
            f"{a} - {b}": {metric: paired(runs[target], a, b, metric) for metric in METRICS}
            for a, b in PAIRS
            if a in runs[target] and b in runs[target]
        }
        summary[target] = {
            "task": target_task(target),
            "in_source_hull": in_source_hull(target_task(target)),
            "best_sk": best_sk,
            "level": None if level is None else round(level, 1),
            "methods": rows,
            "paired": {pair: {m: _rounded(d) for m, d in by_metric.items()} for pair, by_metric in differences.items()},
            "claims": claims(differences),
        }
    return summary


def claims(differences: dict[str, dict[str, carol.Interval | None]]) -> dict[str, str]:
    """The issue's claims on one target, read from its paired differences ({"A - B": {metric: interval}}) as
    'supported', 'contradicted' or 'undecided' (carol.verdict): C4, CARoL converges faster than LfS (area under
    the curve); C5, CARoL+'s final return is at least LfS's (supported: above; contradicted: below)."""
    out: dict[str, str] = {}
    if "CARoL - LfS" in differences:
        out["C4 CARoL auc vs LfS"] = carol.verdict(differences["CARoL - LfS"]["auc"])
    if "CARoL+ - LfS" in differences:
        out["C5 CARoL+ final vs LfS"] = carol.verdict(differences["CARoL+ - LfS"]["final"])
    return out


def _rounded(interval: carol.Interval | None) -> dict[str, float] | None:
    """An interval as the summary stores it: mean and bounds to 0.1."""
    if interval is None:
        return None
    return {
        **interval.to_dict(),
        "mean": round(interval.mean, 1),
        "low": round(interval.low, 1),
        "high": round(interval.high, 1),
    }


def _interval_text(cell: dict[str, float] | None, signed: bool = False) -> str:
    if cell is None:
        return "-"
    sign = "+" if signed else ""
    return f"{cell['mean']:{sign}.0f} [{cell['low']:{sign}.0f}, {cell['high']:{sign}.0f}]"


def format_summary(summary: dict[str, Any], sk: dict[str, Any]) -> str:
    """Markdown: per target the best SK and each method's final return and AUC (mean [95% seed-bootstrap
    interval]); the paired differences; the env steps until each method reaches the best SK's level."""
    methods = [m for m in METHODS if any(m in s["methods"] for s in summary.values())]
    seeds = sorted({seed for s in summary.values() for row in s["methods"].values() for seed in row["seeds"]})
    lines = [
        f"Seeds {', '.join(map(str, seeds))}; mean [95% seed-bootstrap interval].",
        "",
        "| target (g, F_w) | hull | best SK | "
        + " | ".join(f"{m} final" for m in methods)
        + " | "
        + " | ".join(f"{m} AUC" for m in methods)
        + " |",
        "|" + "---|" * (3 + 2 * len(methods)),
    ]
    for target, s in summary.items():
        g, w = s["task"]
        best = sk.get(target, {})
        best_txt = max(best.items(), key=lambda kv: kv[1]["mean"]) if best else None
        sk_txt = f"{best_txt[1]['mean']:.0f} ({best_txt[0]})" if best_txt else "-"
        cells = [_interval_text(s["methods"][m]["final"]) if m in s["methods"] else "-" for m in methods]
        cells += [_interval_text(s["methods"][m]["auc"]) if m in s["methods"] else "-" for m in methods]
        lines.append(
            f"| {target}: ({g:g}, {w:g}) | {'in' if s['in_source_hull'] else 'out'} | {sk_txt} | "
            + " | ".join(cells)
            + " |"
        )
    pairs = [f"{a} - {b}" for a, b in PAIRS if any(f"{a} - {b}" in s["paired"] for s in summary.values())]
    if pairs:
        lines += [
            "",
            "Paired differences over the shared seeds (the same evaluation episodes for every method), "
            "mean [95% seed-bootstrap interval]:",
            "",
            "| target | " + " | ".join(f"{p} {m}" for p in pairs for m in METRICS) + " | claims |",
            "|" + "---|" * (2 + len(METRICS) * len(pairs)),
        ]
        for target, s in summary.items():
            cells = [_interval_text(s["paired"].get(p, {}).get(m), signed=True) for p in pairs for m in METRICS]
            verdicts = "; ".join(f"{claim}: {v}" for claim, v in s["claims"].items()) or "-"
            lines.append(f"| {target} | " + " | ".join(cells) + f" | {verdicts} |")
    lines += [
        "",
        "Env steps until the seed-mean evaluation return reaches the best SK's level (best SK - 20 %):",
        "",
        "| target | level | " + " | ".join(methods) + " |",
        "|" + "---|" * (2 + len(methods)),
    ]
    for target, s in summary.items():
        level = "-" if s["level"] is None else f"{s['level']:.0f}"
        steps = " | ".join(_steps_text(s["methods"].get(m)) for m in methods)
        lines.append(f"| {target} | {level} | {steps} |")
    return "\n".join(lines)


def _steps_text(row: dict[str, Any] | None) -> str:
    if row is None:
        return "-"
    return "never" if row["steps_to_level"] is None else str(row["steps_to_level"])


def plot_curves(runs: dict[str, dict[str, list[dict[str, Any]]]], sk: dict[str, Any], path: Path, title: str) -> Path:
    """A grid like the paper's reward figure: seed-mean evaluation return (band: min..max over seeds) per
    method against env steps, one panel per target; dashed lines: each source applied directly (SK)."""
    targets = ordered_targets(runs)
    fig, axes = panel_grid(len(targets), 5, (3.4, 2.8))
    for ax, target in zip(axes.flat, targets, strict=False):
        for method, records in runs[target].items():
            steps, curves = curve_matrix(records)
            ax.plot(steps, curves.mean(0), color=COLORS.get(method), label=method, lw=1.5)
            ax.fill_between(steps, curves.min(0), curves.max(0), color=COLORS.get(method), alpha=0.15, lw=0)
        for k, (name, v) in enumerate(sk.get(target, {}).items()):
            ax.axhline(v["mean"], ls="--", lw=0.8, color=f"C{k + 5}", label=f"SK {name}")
        g, w = target_task(target)
        label_panel(ax, f"({target}) g={g:g}, F_w={w:g}" + ("" if in_source_hull((g, w)) else "  [out of hull]"))
    return save_grid(fig, axes, len(targets), title, path, 0.05)
