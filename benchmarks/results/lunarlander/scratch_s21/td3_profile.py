"""Scratch (session 21, not a project command): cProfile of one CARoL TD3 run on target f (seed 0, 12,000 env
steps, evaluations every 4,000 of 5 episodes), as `compare` runs it; prints the top functions by own time and
by cumulative time.

    PYTHONPATH=. python benchmarks/results/lunarlander/scratch_s21/td3_profile.py [METHOD]
"""

import cProfile
import json
import pstats
import shutil
import sys
from dataclasses import replace
from pathlib import Path

from experiments.lunarlander import comparison
from experiments.lunarlander.settings import AdaptSettings

if __name__ == "__main__":
    method = sys.argv[1] if len(sys.argv) > 1 else "CARoL"
    out = Path(f"/tmp/td3prof_{method}")
    shutil.rmtree(out, ignore_errors=True)
    settings = replace(AdaptSettings(), timesteps=12000, eval_every=4000, eval_episodes=5, final_eval_episodes=5)
    table = json.loads(Path("benchmarks/results/lunarlander/study_td3/weights_td3.json").read_text())["table"]
    spec = comparison.RunSpec("td3", "f", method, 0)
    profile = cProfile.Profile()
    profile.enable()
    comparison.run_one((spec, settings, Path("policies/lunarlander"), out, table["f"]["weights"], {}))
    profile.disable()
    stats = pstats.Stats(profile)
    stats.sort_stats("tottime").print_stats(30)
    stats.sort_stats("cumulative").print_stats(45)
