"""CARoL - PD and CARoL - MAML AUC with and without the step-0 evaluation, on every target of a study.

The study's AUC (experiments.lunarlander.report) is the mean of the evaluation points, step 0 included. At
step 0 CARoL, PD and LfS share the untrained network of a seed, while MAML starts from its meta-initialisation;
this separates how much of CARoL - MAML comes from that one point. The differences are the report's own
(`report.paired`), on the run records as they are and with each curve's first point dropped. Run from the
repository root:
    PYTHONPATH=. .venv/bin/python benchmarks/results/lunarlander/scratch_s24/auc_without_step0.py [ALG]
"""

import sys
from pathlib import Path

from experiments.lunarlander import report


def without_step0(records: list[dict]) -> list[dict]:
    return [{**r, "curve": r["curve"][1:]} for r in records]


def main() -> None:
    algorithm = sys.argv[1] if len(sys.argv) > 1 else "dqn"
    runs = report.load_runs(Path(f"benchmarks/results/lunarlander/study_{algorithm}"), algorithm)
    for target, by_method in sorted(runs.items()):
        if any(len(by_method.get(m, [])) < 5 for m in ("CARoL", "PD", "MAML")):
            continue
        step0 = {m: [round(r["curve"][0][1]) for r in by_method[m]] for m in ("CARoL", "PD", "MAML")}
        print(f"{target}: step-0 evaluations {step0}")
        trimmed = {m: without_step0(records) for m, records in by_method.items()}
        for other in ("PD", "MAML"):
            for label, methods in (("points 0-10", by_method), ("points 1-10", trimmed)):
                d = report.paired(methods, "CARoL", other, "auc")
                print(f"  CARoL - {other} AUC, {label}: {d.mean:+.1f} [{d.low:+.1f}, {d.high:+.1f}]")


if __name__ == "__main__":
    main()
