"""The CarRacing adaptation study's report: reward curves like the paper's figure, a flat summary, and the
paired differences with their verdicts, from the finished runs of a study folder (adaptation.py).

Intervals over seeds: the curves, the summary rows and the paired differences (the same seeds and evaluation
episodes for both sides) give the mean with its Student-t 95% interval over the seeds, and a difference's
verdict is read from its interval (carol.verdict). A budget is a fraction of the runs' env steps: the
first curve point at or after it. "final" is the final evaluation (final_eval_episodes episodes, the SK's).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from carol.statistics import t_interval as carol_t_interval
from carol.statistics import verdict as carol_verdict
from experiments.carracing import adaptation
from experiments.carracing.adaptation import METHODS, RESULTS_FOLDER, SK_FILE
from experiments.carracing.tasks import target_friction
from experiments.figures import label_panel, panel_grid, save_grid
from experiments.lunarlander.report import curve_matrix
from runkit.errors import UsageError
from runkit.runs import write_json

#: Fractions of the budget the summary and the paired differences are read at.
BUDGET_FRACTIONS = (0.25, 0.5, 1.0)
#: The paired differences: (a, b) for a - b; "best SK" is the source with the highest final SK on the target.
PAIRS = (("CARoL", "PD"), ("CARoL", "LfS"), ("CARoL", "best SK"), ("CARoL+", "CARoL"))
COLORS = {"CARoL": "tab:red", "CARoL+": "tab:purple", "PD": "tab:green", "LfS": "tab:blue"}
SUMMARY_FILE, CURVES_FILE = "summary.json", "curves.png"


def t_interval(values: np.ndarray | list[float], level: float = 0.95) -> tuple[float, float | None, float | None]:
    """(mean, low, high): the mean of ``values`` (one per seed) with its Student-t interval at ``level``
    (carol.t_interval); no bounds (None) with fewer than 2 values."""
    found = carol_t_interval(values, level)
    return (float(np.mean(values)), None, None) if found is None else (found.mean, found.low, found.high)


def load_runs(out: Path) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """{target: {method: [run records sorted by seed]}} of every finished run under ``out``, targets by friction;
    UsageError when the runs were made with different settings (their curves and budgets would not compare)."""
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {}
    settings = None
    for path in sorted((out / RESULTS_FOLDER).glob("*/*/seed*.json")):
        record = json.loads(path.read_text())
        settings = record["settings"] if settings is None else settings
        if record["settings"] != settings:
            raise UsageError(f"{path} was made with other settings than the other runs of {out}: one study, one "
                             "set of settings")  # fmt: skip
        runs.setdefault(record["target"], {}).setdefault(record["method"], []).append(record)
    for by_method in runs.values():
        for records in by_method.values():
            records.sort(key=lambda r: r["seed"])
    return dict(sorted(runs.items(), key=lambda kv: target_friction(kv[0])))


def budget_index(steps: np.ndarray, fraction: float, timesteps: int) -> int | None:
    """Index of the first curve point at or after ``fraction`` x ``timesteps`` env steps (None: not reached)."""
    hit = np.nonzero(steps >= fraction * timesteps)[0]
    return int(hit[0]) if hit.size else None


def per_seed(records: list[dict[str, Any]], budget: float | str) -> dict[int, float]:
    """{seed: mean return} of one method's runs at a budget fraction (its curve) or at "final"."""
    if budget == "final":
        return {r["seed"]: float(r["final"]["mean"]) for r in records}
    steps, curves = curve_matrix(records)
    index = budget_index(steps, float(budget), records[0]["settings"]["timesteps"])
    return {} if index is None else {r["seed"]: float(v) for r, v in zip(records, curves[:, index], strict=True)}


def sk_values(sk: dict[str, Any], target: str, curve_episodes: int) -> dict[str, dict[str, float]]:
    """Per source its SK on ``target``: "final" (all the final evaluation's episodes) and "curve" (the first
    ``curve_episodes``, the curve's episodes)."""
    return {name: {"final": row["mean"], "curve": float(np.mean(row["returns"][:curve_episodes]))}
            for name, row in sk.get(target, {}).items()}  # fmt: skip


def budgets(records: list[dict[str, Any]]) -> list[tuple[float | str, int]]:
    """(budget, env steps) of BUDGET_FRACTIONS and "final" for a study's runs."""
    steps, _ = curve_matrix(records)
    timesteps = records[0]["settings"]["timesteps"]
    found = [(f, budget_index(steps, f, timesteps)) for f in BUDGET_FRACTIONS]
    return [(f, int(steps[i])) for f, i in found if i is not None] + [("final", int(records[0]["env_steps"]))]


def summary_rows(runs: dict[str, dict[str, list[dict[str, Any]]]]) -> list[dict[str, Any]]:
    """One row per (target, method, budget): mean return over seeds with its Student-t 95% interval."""
    rows = []
    for target, by_method in runs.items():
        for method in [m for m in METHODS if m in by_method]:
            for budget, steps in budgets(by_method[method]):
                values = list(per_seed(by_method[method], budget).values())
                mean, low, high = t_interval(values)
                rows.append({"target": target, "method": method, "budget": budget, "env_steps": steps,
                             "mean": round(mean, 2), "ci_low": _round(low), "ci_high": _round(high),
                             "n_seeds": len(values)})  # fmt: skip
    return rows


def side(by_method: dict[str, list[dict[str, Any]]], name: str, budget: float | str, sk: dict[str, dict[str, float]],
         seeds: list[int]) -> dict[int, float]:  # fmt: skip
    """{seed: value} of one side of a paired difference: a method's runs, or the best SK (the same per seed)."""
    if name != "best SK":
        return per_seed(by_method[name], budget) if name in by_method else {}
    if not sk:
        return {}
    best = max(sk, key=lambda s: sk[s]["final"])
    return dict.fromkeys(seeds, sk[best]["final" if budget == "final" else "curve"])


def differences(runs: dict[str, dict[str, list[dict[str, Any]]]], sk: dict[str, Any]) -> list[dict[str, Any]]:
    """The paired differences of PAIRS per target and budget over the seeds both sides have, with verdicts."""
    rows = []
    for target, by_method in runs.items():
        for a, b in PAIRS:
            if a not in by_method:
                continue
            episodes = by_method[a][0]["settings"]["eval_episodes"]
            for budget, steps in budgets(by_method[a]):
                x = per_seed(by_method[a], budget)
                y = side(by_method, b, budget, sk_values(sk, target, episodes), sorted(x))
                seeds = sorted(set(x) & set(y))
                if not seeds:
                    continue
                diff = [x[s] - y[s] for s in seeds]
                found = carol_t_interval(diff)
                rows.append({"target": target, "difference": f"{a} - {b}", "budget": budget, "env_steps": steps,
                             "mean": round(float(np.mean(diff)), 2),
                             "low": None if found is None else round(found.low, 2),
                             "high": None if found is None else round(found.high, 2), "n_seeds": len(seeds),
                             "verdict": carol_verdict(found, min_seeds=2)})  # fmt: skip
    return rows


def plot_curves(runs: dict[str, dict[str, list[dict[str, Any]]]], sk: dict[str, Any], path: Path) -> Path:
    """The paper's reward figure: per target a panel of each method's seed-mean evaluation return against env
    steps with its Student-t 95% band over seeds; dashed lines: each source applied directly (SK, final)."""
    fig, axes = panel_grid(len(runs), 4, (3.6, 2.9))
    for ax, (target, by_method) in zip(axes.flat, runs.items(), strict=False):
        for method in [m for m in METHODS if m in by_method]:
            steps, curves = curve_matrix(by_method[method])
            bounds = [t_interval(curves[:, i]) for i in range(len(steps))]
            ax.plot(steps, [mean for mean, _, _ in bounds], color=COLORS.get(method), label=method, lw=1.5)
            if len(by_method[method]) > 1:
                ax.fill_between(steps, [lo for _, lo, _ in bounds], [hi for _, _, hi in bounds],
                                color=COLORS.get(method), alpha=0.15, lw=0)  # fmt: skip
        for k, (name, row) in enumerate(sk.get(target, {}).items()):
            ax.axhline(row["mean"], ls="--", lw=0.9, color=f"C{k + 5}", label=f"SK {name}")
        label_panel(ax, f"({target}) mu = {target_friction(target):g}")
    title = "CarRacing with friction: adaptation (mean over seeds, Student-t 95% band)"
    return save_grid(fig, axes, len(runs), title, path, 0.06)


def format_differences(rows: list[dict[str, Any]]) -> str:
    """Markdown: each paired difference, mean [Student-t 95% interval over seeds] and verdict."""
    lines = ["| target | difference | budget (env steps) | mean [95% t interval] | seeds | verdict |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        budget = "final" if r["budget"] == "final" else f"{r['budget']:.0%}"
        bounds = "one seed" if r["low"] is None else f"{r['low']:+.1f}, {r['high']:+.1f}"
        lines.append(f"| {r['target']} | {r['difference']} | {budget} ({r['env_steps']:,}) | {r['mean']:+.1f} "
                     f"[{bounds}] | {r['n_seeds']} | {r['verdict']} |")  # fmt: skip
    return "\n".join(lines)


def run_study(targets: list[str], methods: list[str], seeds: list[int], settings: Any, sources_root: Path,
              out: Path, jobs: int) -> dict[str, Any]:  # fmt: skip
    """adaptation.study (every pending run, SK), then the report of ``out``; returns the report's summary."""
    from runkit.locking import exclusive_lock

    adaptation.study(targets, methods, seeds, settings, sources_root, out, jobs)
    with exclusive_lock(adaptation.study_lock(out)):
        return write_report(out)


def write_report(out: Path) -> dict[str, Any]:
    """OUT/summary.json (rows and paired differences) and OUT/curves.png from the finished runs in ``out``;
    UsageError when there are none."""
    runs = load_runs(out)
    if not runs:
        raise UsageError(f"no finished adaptation runs under {out / RESULTS_FOLDER}")
    sk_path = out / SK_FILE
    sk = json.loads(sk_path.read_text())["targets"] if sk_path.is_file() else {}
    summary = {"rows": summary_rows(runs), "differences": differences(runs, sk)}
    write_json(out / SUMMARY_FILE, summary)
    plot_curves(runs, sk, out / CURVES_FILE)
    print(format_differences(summary["differences"]), flush=True)
    return summary


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 2)
