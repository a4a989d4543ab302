"""The changing-ground benchmark's flat summary, its claims and the weight-trace plot.

A unit of replication is a pipeline seed: a method's metric is its mean over that seed's evaluation episodes
(the same reset seeds for every method); a claim pairs two methods over the seeds both have, with a Student-t
95% interval of the difference less the claim's margin (offroad_sim.adaptation.claims).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from offroad_sim.online.latency import median_latency
from offroad_sim.online.protocol import METHODS, ONLINE_METHODS, TARGETS, file_stem
from runkit.errors import UsageError
from runkit.runs import UNITS_ARCHIVE, write_json

Row = dict[str, Any]
ROW_KEYS = ("target", "changing", "method", "pipeline_seed", "episodes", "successes", "roll_mean_deg",
            "pitch_mean_deg", "latency_steps_median", "changes_tracked", "changes_censored")  # fmt: skip
"""The keys of a summary row, in order (the latency keys None for methods whose weights do not change)."""
CLAIMS = (
    ("CARoL online", "CARoL", True, 0.10),
    ("CARoL online", "CARoL", False, -0.02),
    ("CARoL quality", "CARoL", None, 0.0),
    ("CARoL whole", "CARoL", None, 0.0),
    ("CARoL online", "oracle switcher", None, 0.0),
)
"""(method, baseline, on changing targets (True), the stationary one (False) or all (None), margin): the claim
"method's success >= baseline's + margin"."""
ANGLE_CLAIMS = (("CARoL online", "CARoL"),)
"""(method, baseline) whose mean |roll| and |pitch| (deg) are compared on every target: "method tilts less"."""
ANGLES = ("roll_mean_deg", "pitch_mean_deg")


def unit_row(target: str, method: str, seed: int, part: dict[str, Any]) -> Row:
    """One summary row of a unit's part."""
    results = part["results"]
    n = len(results)
    online = method in ONLINE_METHODS
    return {"target": target, "changing": TARGETS[target], "method": method, "pipeline_seed": seed, "episodes": n,
            "successes": int(sum(r["success"] for r in results)),
            "roll_mean_deg": sum(r["mean_abs_roll"] for r in results) / n,
            "pitch_mean_deg": sum(r["mean_abs_pitch"] for r in results) / n,
            "latency_steps_median": median_latency(part["latencies"]) if online else None,
            "changes_tracked": len(part["latencies"]) if online else None,
            "changes_censored": part["censored"] if online else None}  # fmt: skip


def summary_rows(out: Path) -> list[Row]:
    """One row per finished method unit under `out`, sorted by target, method and seed."""
    rows = []
    for target in TARGETS:
        for folder in sorted((out / target / "parts").glob("seed*")):
            seed = int(folder.name[4:])
            for method in METHODS:
                path = folder / f"{file_stem(method)}.json"
                if path.is_file():
                    rows.append(unit_row(target, method, seed, json.loads(path.read_text())))
    order = list(TARGETS)
    return sorted(rows, key=lambda r: (order.index(r["target"]), METHODS.index(r["method"]), r["pipeline_seed"]))


def claim_rows(rows: list[Row]) -> list[Row]:
    """Per claim of CLAIMS and target it covers: the paired success difference less the margin (Student-t 95%
    over seeds) and its verdict; then per ANGLE_CLAIMS pair, angle and target, the paired difference of the
    angle (supported when the method's is lower)."""
    from offroad_sim.adaptation.claims import paired, verdict

    found = []
    for method, baseline, changing, margin in CLAIMS:
        for target in TARGETS:
            if changing is not None and TARGETS[target] != changing:
                continue
            a, b = (_by_seed(rows, target, m, "success") for m in (method, baseline))
            diff = paired({k: v - margin for k, v in a.items()}, b)
            found.append({"target": target, "method": method, "baseline": baseline, "metric": "success",
                          "margin": margin, "interval": diff, "verdict": verdict(diff, True)})  # fmt: skip
    for method, baseline in ANGLE_CLAIMS:
        for metric in ANGLES:
            for target in TARGETS:
                diff = paired(*(_by_seed(rows, target, m, metric) for m in (method, baseline)))
                found.append({"target": target, "method": method, "baseline": baseline, "metric": metric,
                              "margin": 0.0, "interval": diff, "verdict": verdict(diff, False)})  # fmt: skip
    return found


def _by_seed(rows: list[Row], target: str, method: str, metric: str) -> dict[tuple[int, int], float]:
    """(pipeline seed, 0) -> `method`'s `metric` on `target`, "success" (the rate) or a row key: the pair key of
    adaptation.claims."""
    return {(r["pipeline_seed"], 0): r["successes"] / r["episodes"] if metric == "success" else r[metric]
            for r in rows if r["target"] == target and r["method"] == method}  # fmt: skip


def write_summary(out: Path, path: Path | None = None) -> Path:
    """Write {"rows": summary_rows(out), "claims": claim_rows(...)} to `path` (default out/summary.json);
    UsageError when `out` holds no finished unit (a summary of nothing would replace the committed one)."""
    rows = summary_rows(out)
    if not rows:
        raise UsageError(f"{out}: no finished units (run the benchmark first, or unpack the committed ones: tar "
                         f"xzf {out / UNITS_ARCHIVE} -C {out})")  # fmt: skip
    path = out / "summary.json" if path is None else path
    write_json(path, {"rows": rows, "claims": claim_rows(rows)})
    return path


def plot_traces(out: Path, path: Path, seed: int = 0) -> Path:
    """A PNG of the kept traces of CARoL online at pipeline `seed` on every changing target that has them: the
    concrete weight and the ground's side under the wheels per step, one panel per target. FileNotFoundError
    without any."""
    files = {t: out / t / "parts" / f"seed{seed}" / "CARoL_online.json" for t, changing in TARGETS.items() if changing}
    targets = [t for t, f in files.items() if f.is_file()]
    if not targets:
        raise FileNotFoundError(2, "no CARoL online units", str(files[next(iter(files))]))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from runkit.atomic import atomic_write

    fig, axes = plt.subplots(len(targets), 1, figsize=(8, 2.6 * len(targets)), squeeze=False)
    for ax, target in zip(axes[:, 0], targets, strict=True):
        part = json.loads(files[target].read_text())
        for k, trace in enumerate(part["traces"]):
            ax.plot(trace["weight"], color=f"C{k}", label=f"weight, episode {trace['seed']}")
            ax.plot([f >= 0.65 for f in trace["friction"]], color=f"C{k}", ls=":", lw=1)
        ax.set(title=f"{target}: concrete weight (solid), concrete under the wheels (dotted)", xlabel="step",
               ylim=(-0.05, 1.05))  # fmt: skip
        ax.legend(fontsize=7, loc="center right")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return path
