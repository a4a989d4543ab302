"""CARoL - MAML (and CARoL - PD) AUC with and without the step-0 evaluation, DQN study, every target.

The study's AUC is the mean of the 11 evaluation points, step 0 included. At step 0 CARoL, PD and LfS share
the untrained network of a seed, while MAML starts from its meta-initialisation; this separates how much of
CARoL - MAML comes from that one point. Run from the repository root:
    PYTHONPATH=. .venv/bin/python benchmarks/results/lunarlander/scratch_s24/auc_without_step0.py [ALG]
"""

import json
import sys
from pathlib import Path

from carol import paired_difference


def auc(run: dict, skip_first: bool) -> float:
    points = [p[1] for p in run["curve"]][1 if skip_first else 0:]
    return sum(points) / len(points)


def main() -> None:
    algorithm = sys.argv[1] if len(sys.argv) > 1 else "dqn"
    root = Path(f"benchmarks/results/lunarlander/study_{algorithm}/results/{algorithm}")
    for target in sorted(p.name for p in root.iterdir()):
        runs = {m: [json.loads((root / target / m / f"seed{s}.json").read_text()) for s in range(5)]
                for m in ("CARoL", "PD", "MAML") if (root / target / m / "seed4.json").is_file()}
        if len(runs) < 3:
            continue
        step0 = {m: [round(r["curve"][0][1]) for r in rs] for m, rs in runs.items()}
        print(f"{target}: step-0 evaluations {step0}")
        for other in ("PD", "MAML"):
            for skip in (False, True):
                d = paired_difference([auc(r, skip) for r in runs["CARoL"]], [auc(r, skip) for r in runs[other]])
                label = "points 1-10" if skip else "points 0-10"
                print(f"  CARoL - {other} AUC, {label}: {d.mean:+.0f} [{d.low:+.0f}, {d.high:+.0f}]")


if __name__ == "__main__":
    main()
