"""Interim report of a study on the targets whose CARoL, CARoL+ and LfS runs all have >= 5 seeds.

While a study's PD and MAML runs are still running, `report` would summarise every target with whatever runs
exist. This prints the report's own summary (`report.summarise`, `report.format_summary`: the same paired
seed-bootstrap differences and claims) for the targets where CARoL, CARoL+ and LfS all ran seeds 0-4, with
only those three methods. Run from the repository root:
    PYTHONPATH=. .venv/bin/python benchmarks/results/lunarlander/scratch_s25/interim_unnamed.py [ALG]
"""

import json
import sys
from pathlib import Path

from experiments.lunarlander import report
from experiments.lunarlander.tasks import TARGET_TASKS

METHODS = ("CARoL", "CARoL+", "LfS")


def main() -> None:
    algorithm = sys.argv[1] if len(sys.argv) > 1 else "td3"
    out = Path(f"benchmarks/results/lunarlander/study_{algorithm}")
    runs = report.load_runs(out, algorithm)
    complete = {target: {m: by_method[m] for m in METHODS}
                for target, by_method in runs.items()
                if target not in TARGET_TASKS and all(len(by_method.get(m, [])) >= 5 for m in METHODS)}
    if not complete:
        print("no unnamed target has 5 seeds of CARoL, CARoL+ and LfS yet")
        return
    sk = json.loads((out / f"sk_{algorithm}.json").read_text())
    summary = report.summarise(complete, sk)
    print(report.format_summary(summary, sk))
    for target, s in summary.items():
        print(f"{target}: {s['claims']}")


if __name__ == "__main__":
    main()
