"""Scratch (not a project command): issue 16's learning-quality check of PPO minibatch 1024 against today's
512 (pre-registered in bba6117 for --n-envs 2, and in the commit after it for --n-envs 1). Trains the
TrainConfig of `python -m offroad_sim.train --terrain T --n-envs N --timesteps 400000 --seed S --batch-size B`
by the project's training loop (offroad_sim.training.loop.train) into runs/s27/quality/<T>-b<B>-seed<S> (N = 2)
or <T>-n1-b<B>-seed<S> (N = 1); a stopped run resumes from its checkpoint. Arguments: seed, terrain, N, batch
sizes. Evaluate each with `python -m offroad_sim.evaluate --policy RUN/final_model.zip --terrain T
--episodes 50 --json`. Run from the repository root with PYTHONPATH=."""

import sys
from pathlib import Path

from offroad_sim.training.config import PPOConfig, TrainConfig
from offroad_sim.training.loop import train

if __name__ == "__main__":
    seed, terrain, n_envs, batches = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), [int(b) for b in sys.argv[4:]]
    for batch in batches:
        label = "" if n_envs == 2 else f"n{n_envs}-"
        out = Path(f"runs/s27/quality/{terrain}-{label}b{batch}-seed{seed}")
        if (out / "final_model.zip").is_file():
            continue
        cfg = TrainConfig(terrain=terrain, timesteps=400_000, seed=seed, n_envs=n_envs,
                          ppo=PPOConfig(batch_size=batch))
        resume = (out / "checkpoints" / "latest.zip").is_file()
        out.mkdir(parents=True, exist_ok=True)
        command = (f"python -m offroad_sim.train --terrain {terrain} --n-envs {n_envs} --timesteps 400000 "
                   f"--seed {seed} --batch-size {batch} (via scratch_s27/quality.py)")
        train(cfg, out, command=command, resume=resume, progress=False)
