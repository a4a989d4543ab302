"""Adaptation episodes each method needs to reach a success rate, from an adapt run folder, as JSON.

    python -m offroad_sim.adapt --target rock --seeds 0 1 2 --out runs/adapt-rock
    python -m benchmarks.adaptation_episodes --run runs/adapt-rock [--threshold 0.8]

For every method and pipeline seed: the number of adaptation episodes after which an iteration's
on-policy episodes first succeed at >= threshold (null when never within the budget), plus the
held-out evaluation success of the final policy.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def episodes_to_threshold(curve: list[dict], threshold: float) -> int | None:
    """Episodes collected up to and including the first iteration whose success >= threshold."""
    for row in curve:
        if row["success"] is not None and not np.isnan(row["success"]) and row["success"] >= threshold:
            return int(row["episodes"])
    return None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter, allow_abbrev=False
    )
    parser.add_argument("--run", type=Path, required=True, help="run folder written by python -m offroad_sim.adapt")
    parser.add_argument("--threshold", type=float, default=0.8, help="success rate to reach, in (0, 1]")
    args = parser.parse_args(argv)
    results = args.run / "results.json"
    if not results.is_file():
        parser.error(f"{results} not found: run python -m offroad_sim.adapt first")
    if not 0 < args.threshold <= 1:
        parser.error("--threshold must lie in (0, 1]")
    runs = [r for r in json.loads(results.read_text()) if "seed" in r]
    report: dict[str, dict] = {}
    for name in runs[0]["curves"]:
        per_seed = [episodes_to_threshold(r["curves"][name], args.threshold) for r in runs]
        budget = runs[0]["curves"][name][-1]["episodes"]
        report[name] = {
            "episodes_to_threshold": per_seed,
            "reached": sum(e is not None for e in per_seed),
            "seeds": len(per_seed),
            "budget_episodes": budget,
            "final_eval_success": [r["summary"][name]["success_rate"] for r in runs],
        }
    print(json.dumps({"run": str(args.run), "threshold": args.threshold, "methods": report}))


if __name__ == "__main__":
    main()
