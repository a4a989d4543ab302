"""Summary tables and reward-curve figures of a LunarLander comparison folder."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from experiments.lunarlander.comparison import METHODS
from experiments.lunarlander.tasks import in_source_hull, ordered_targets, target_task

COLORS = {"CARoL": "tab:red", "CARoL+": "tab:purple", "PD": "tab:green", "LfS": "tab:blue", "MAML": "tab:orange"}


def load_runs(out: Path, algorithm: str) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """{target: {method: [run records sorted by seed]}} of every finished run under ``out``."""
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for path in sorted((out / "runs" / algorithm).glob("*/*/seed*.json")):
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


def steps_to_reach(steps: np.ndarray, mean_curve: np.ndarray, level: float) -> int | None:
    """First checkpoint (env steps) where the seed-mean evaluation return reaches ``level``; None if never."""
    hit = np.nonzero(mean_curve >= level)[0]
    return int(steps[hit[0]]) if hit.size else None


def sk_level(best_sk: float, tolerance: float = 0.2) -> float:
    """The return that counts as 'reached the best source': within ``tolerance`` x |best SK| below it."""
    return best_sk - tolerance * abs(best_sk)


def summarise(runs: dict[str, dict[str, list[dict[str, Any]]]], sk: dict[str, Any]) -> dict[str, Any]:
    """Per target and method: seeds, final return (mean, std over seeds), area under the curve (mean of the
    evaluation curve), env steps until the seed-mean curve reaches :func:`sk_level` of the best SK, claims."""
    summary: dict[str, Any] = {}
    for target in ordered_targets(runs):
        best_sk = max(v["mean"] for v in sk[target].values()) if target in sk else None
        level = None if best_sk is None else sk_level(best_sk)
        rows: dict[str, Any] = {}
        for method in [m for m in METHODS if m in runs[target]]:
            records = runs[target][method]
            steps, curves = curve_matrix(records)
            finals = np.array([r["final"]["mean"] for r in records])
            rows[method] = {
                "seeds": [r["seed"] for r in records],
                "final_mean": round(float(finals.mean()), 1),
                "final_std": round(float(finals.std()), 1),
                "auc_mean_return": round(float(curves.mean()), 1),
                "steps_to_level": None if level is None else steps_to_reach(steps, curves.mean(0), level),
            }
        summary[target] = {
            "task": target_task(target),
            "in_source_hull": in_source_hull(target_task(target)),
            "best_sk": best_sk,
            "level": None if level is None else round(level, 1),
            "methods": rows,
            "claims": claims(rows),
        }
    return summary


def claims(rows: dict[str, Any]) -> dict[str, bool | None]:
    """The issue's claims on one target: CARoL faster than LfS (larger area under the curve) and CARoL+'s
    seed-mean final return >= LfS's."""
    if "LfS" not in rows:
        return {}
    lfs = rows["LfS"]
    out: dict[str, bool | None] = {}
    if "CARoL" in rows:
        out["carol_auc_above_lfs"] = rows["CARoL"]["auc_mean_return"] > lfs["auc_mean_return"]
    if "CARoL+" in rows:
        out["carol_plus_final_at_least_lfs"] = rows["CARoL+"]["final_mean"] >= lfs["final_mean"]
    return out


def format_summary(summary: dict[str, Any], sk: dict[str, Any]) -> str:
    """Markdown: one row per target, final return mean +- std over seeds per method, best SK, AUC."""
    methods = [m for m in METHODS if any(m in s["methods"] for s in summary.values())]
    head = ("| target (g, F_w) | hull | best SK | " + " | ".join(f"{m} final" for m in methods) + " | "
            + " | ".join(f"{m} AUC" for m in methods) + " |")
    lines = [head, "|" + "---|" * (3 + 2 * len(methods))]
    for target, s in summary.items():
        g, w = s["task"]
        best = sk.get(target, {})
        best_txt = (max(best.items(), key=lambda kv: kv[1]["mean"]) if best else None)
        sk_txt = f"{best_txt[1]['mean']:.0f} ({best_txt[0]})" if best_txt else "-"
        finals = " | ".join(
            f"{s['methods'][m]['final_mean']:.0f} +- {s['methods'][m]['final_std']:.0f}" if m in s["methods"] else "-"
            for m in methods)
        aucs = " | ".join(f"{s['methods'][m]['auc_mean_return']:.0f}" if m in s["methods"] else "-" for m in methods)
        lines.append(f"| {target}: ({g:g}, {w:g}) | {'in' if s['in_source_hull'] else 'out'} | {sk_txt} | "
                     f"{finals} | {aucs} |")
    lines += ["", "Env steps until the seed-mean evaluation return reaches the best SK's level (best SK - 20 %):", "",
              "| target | level | " + " | ".join(methods) + " |", "|" + "---|" * (2 + len(methods))]
    for target, s in summary.items():
        level = "-" if s["level"] is None else f"{s['level']:.0f}"
        steps = " | ".join(_steps_text(s["methods"].get(m)) for m in methods)
        lines.append(f"| {target} | {level} | {steps} |")
    return "\n".join(lines)


def _steps_text(row: dict[str, Any] | None) -> str:
    if row is None:
        return "-"
    return "never" if row["steps_to_level"] is None else str(row["steps_to_level"])


def plot_curves(runs: dict[str, dict[str, list[dict[str, Any]]]], sk: dict[str, Any], path: Path,
                title: str) -> Path:
    """A grid like the paper's reward figure: seed-mean evaluation return (band: min..max over seeds) per
    method against env steps, one panel per target; dashed lines: each source applied directly (SK)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    targets = ordered_targets(runs)
    cols = min(5, len(targets))
    rows = int(np.ceil(len(targets) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.8 * rows), squeeze=False)
    for ax, target in zip(axes.flat, targets, strict=False):
        for method, records in runs[target].items():
            steps, curves = curve_matrix(records)
            ax.plot(steps, curves.mean(0), color=COLORS.get(method), label=method, lw=1.5)
            ax.fill_between(steps, curves.min(0), curves.max(0), color=COLORS.get(method), alpha=0.15, lw=0)
        for k, (name, v) in enumerate(sk.get(target, {}).items()):
            ax.axhline(v["mean"], ls="--", lw=0.8, color=f"C{k + 5}", label=f"SK {name}")
        g, w = target_task(target)
        ax.set_title(f"({target}) g={g:g}, F_w={w:g}" + ("" if in_source_hull((g, w)) else "  [out of hull]"),
                     fontsize=9)
        ax.set_xlabel("env steps", fontsize=8)
        ax.set_ylabel("return", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(targets):]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 0.97))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
