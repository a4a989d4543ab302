"""Two sets of finished adapt runs compared method against method, paired by pipeline seed (`python -m
offroad_sim.benchmark compare-runs`).

Each run folder's results.json holds, per pipeline seed, every method's held-out evaluation on the same reset
seeds (offroad_sim.seeds.HELD_OUT_EVAL), so a seed of set A and the same seed of set B drive the same episodes.
The unit of replication is the pipeline seed: per seed the method's success rate (or mean |roll|, |pitch|),
then the difference B - A over the seeds both sets have, with a Student-t 95% interval and a verdict
(offroad_sim.adaptation.claims).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from offroad_sim.adaptation.claims import METRICS, metric, t_interval, verdict
from runkit.errors import UsageError

Row = dict[str, Any]


def run_rows(folders: Sequence[Path], label: str) -> list[Row]:
    """One flat row per (folder, pipeline seed, method) of the folders' results.json: label, run (the folder),
    pipeline_seed, method, episodes, successes, roll_mean_deg, pitch_mean_deg. UsageError for a folder
    without a finished run, or a pipeline seed found in two folders."""
    rows: list[Row] = []
    for folder in folders:
        for entry in read_json(Path(folder) / "results.json"):
            if "seed" not in entry:
                continue  # the run's timing entry
            if any(r["pipeline_seed"] == entry["seed"] for r in rows):
                raise UsageError(f"{label}: pipeline seed {entry['seed']} appears in two run folders")
            for method, s in entry["summary"].items():
                rows.append({"label": label, "run": str(folder), "pipeline_seed": entry["seed"], "method": method,
                             "episodes": s["episodes"], "successes": round(s["success_rate"] * s["episodes"]),
                             "roll_mean_deg": s["roll_mean"], "pitch_mean_deg": s["pitch_mean"]})  # fmt: skip
    return rows


def read_json(path: Path) -> Any:
    """The JSON of a finished run's file; UsageError when it is missing or unreadable."""
    if not path.is_file():
        raise UsageError(f"{path.parent}: no {path.name} (not a finished adapt run)")
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise UsageError(f"{path}: not readable as JSON ({err})") from None


EPISODES_KEYS = ("target", "friction", "eval_episodes")
"""The settings that make a seed's evaluation episodes the same in two runs (with the pipeline seed)."""


def check_same_episodes(folders: Sequence[Path]) -> None:
    """UsageError unless every run folder's config.json has the same target, friction and evaluation episodes
    (else a seed of one run and the same seed of another do not drive the same episodes)."""
    first: dict[str, Any] | None = None
    for folder in folders:
        config = read_json(Path(folder) / "config.json")["config"]
        found = {k: config.get(k) for k in EPISODES_KEYS}
        first = found if first is None else first
        if found != first:
            raise UsageError(f"{folder} evaluates other episodes ({found}) than {folders[0]} ({first}): not paired")


def seed_values(rows: list[Row], method: str, name: str) -> dict[int, float]:
    """Pipeline seed -> `name` (success, roll or pitch) of `method` in `rows`."""
    return {r["pipeline_seed"]: metric(r, name) for r in rows if r["method"] == method}


def paired_claims(a: list[Row], b: list[Row], method_a: str, method_b: str) -> list[dict[str, Any]]:
    """Per metric, B's `method_b` minus A's `method_a` over the common seeds: mean, Student-t 95% interval, n,
    and the verdict of "B is better". UsageError when either method is missing or no seed is common."""
    claims = []
    for name, higher_is_better in METRICS.items():
        va, vb = seed_values(a, method_a, name), seed_values(b, method_b, name)
        if not va or not vb:
            missing = method_a if not va else method_b
            raise UsageError(f"method {missing!r} is not in the runs (methods: {sorted({r['method'] for r in a + b})})")
        common = sorted(set(va) & set(vb))
        if not common:
            raise UsageError(f"the two sets of runs share no pipeline seed (A: {sorted(va)}, B: {sorted(vb)})")
        interval = t_interval(np.array([vb[s] - va[s] for s in common]))
        claims.append({"metric": name, "a": method_a, "b": method_b, "seeds": common,
                       "mean_a": float(np.mean([va[s] for s in common])),
                       "mean_b": float(np.mean([vb[s] for s in common])),
                       "difference": interval, "verdict": verdict(interval, higher_is_better)})  # fmt: skip
    return claims


def compare_runs(a: Sequence[Path], b: Sequence[Path], method_a: str, method_b: str,
                 labels: tuple[str, str] = ("A", "B")) -> dict[str, Any]:  # fmt: skip
    """The flat `rows` of both sets of runs and the `claims` of B's `method_b` against A's `method_a`; UsageError
    unless every run evaluates the same episodes (check_same_episodes)."""
    check_same_episodes([*a, *b])
    rows_a, rows_b = run_rows(a, labels[0]), run_rows(b, labels[1])
    return {
        "labels": list(labels),
        "rows": rows_a + rows_b,
        "claims": paired_claims(rows_a, rows_b, method_a, method_b),
    }


def markdown(result: dict[str, Any]) -> str:
    """The claims as a table: metric, both means, B - A with its interval, n, verdict."""
    a, b = result["labels"]
    lines = [f"| metric | {a} | {b} | {b} - {a} [95% t] | seeds | verdict |", "|---|---|---|---|---|---|"]
    for c in result["claims"]:
        d = c["difference"]
        diff = "n < 2" if d is None else f"{d['mean']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]"
        lines.append(f"| {c['metric']} | {c['a']} {c['mean_a']:.3f} | {c['b']} {c['mean_b']:.3f} | {diff} | "
                     f"{len(c['seeds'])} | {c['verdict']} |")  # fmt: skip
    return "\n".join(lines)
