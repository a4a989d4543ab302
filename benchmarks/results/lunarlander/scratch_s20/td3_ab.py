"""Scratch (session 20, not a project command): one CARoL TD3 run on target f (seed 0, 12,000 env steps,
evaluations every 4,000 of 5 episodes), as `compare` runs it, in one of two variants:
- base: the project's code;
- mode_polyak: SB3's TD3Policy.set_training_mode skipped when the policy is already in that mode, and SB3's
  polyak_update replaced by torch._foreach_mul_ / _foreach_add_.
Prints the wall time and a digest of the curve, the training episodes and the final evaluation (equal digests:
bitwise-equal results).

    PYTHONPATH=. python benchmarks/results/lunarlander/scratch_s20/td3_ab.py base|mode_polyak [METHOD]
"""

import hashlib
import json
import shutil
import sys
import time
from dataclasses import replace
from pathlib import Path

import torch
from stable_baselines3.td3.policies import TD3Policy

import carol.actor_critic_adaptation as actor_critic
from experiments.lunarlander import comparison
from experiments.lunarlander.settings import AdaptSettings


def foreach_polyak(params, target_params, tau):
    with torch.no_grad():
        params, target_params = list(params), list(target_params)
        if params:
            torch._foreach_mul_(target_params, 1 - tau)
            torch._foreach_add_(target_params, params, alpha=tau)


def patch_training_mode() -> None:
    original = TD3Policy.set_training_mode

    def set_training_mode(self, mode):
        if getattr(self, "_mode", None) == mode and self.actor.training == mode and self.critic.training == mode:
            return
        original(self, mode)
        self._mode = mode

    TD3Policy.set_training_mode = set_training_mode


if __name__ == "__main__":
    variant = sys.argv[1]
    method = sys.argv[2] if len(sys.argv) > 2 else "CARoL"
    if variant == "mode_polyak":
        actor_critic.polyak_update = foreach_polyak
        patch_training_mode()
    out = Path(f"/tmp/td3ab_{variant}_{method}")
    shutil.rmtree(out, ignore_errors=True)
    settings = replace(AdaptSettings(), timesteps=12000, eval_every=4000, eval_episodes=5, final_eval_episodes=5)
    table = json.loads(Path("benchmarks/results/lunarlander/study_td3/weights_td3.json").read_text())["table"]
    spec = comparison.RunSpec("td3", "f", method, 0)
    start = time.perf_counter()
    record = comparison.run_one((spec, settings, Path("policies/lunarlander"), out, table["f"]["weights"], {}))
    wall = time.perf_counter() - start
    blob = json.dumps([record["curve"], record["train_episodes"], record["final"]]).encode()
    print(json.dumps({"variant": variant, "method": method, "wall_s": round(wall, 1),
                      "digest": hashlib.sha256(blob).hexdigest()[:16], "final": record["final"]["mean"]}))
