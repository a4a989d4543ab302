"""Scratch (not a project command): issue 16's learning-quality check of a larger PPO minibatch. Trains
TrainConfig(terrain, timesteps=400000, seed, n_envs=2) with today's recipe (batch 256) and with batch 512, by
the project's training loop (offroad_sim.training.loop.train), into runs/s19/quality/<terrain>-b<batch>-seed<seed>;
a stopped run resumes from its checkpoint. Evaluate each with
`python -m offroad_sim.evaluate --policy RUN/final_model.zip --terrain TERRAIN --episodes 50`."""
import sys
from pathlib import Path

from offroad_sim.training.config import PPOConfig, TrainConfig
from offroad_sim.training.loop import train

if __name__ == "__main__":
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    terrains = sys.argv[2:] or ["grass", "concrete"]
    for terrain in terrains:
        for batch in (256, 512):
            out = Path(f"runs/s19/quality/{terrain}-b{batch}-seed{seed}")
            if (out / "final_model.zip").is_file():
                continue
            cfg = TrainConfig(terrain=terrain, timesteps=400_000, seed=seed, n_envs=2, ppo=PPOConfig(batch_size=batch))
            resume = (out / "checkpoints" / "latest.zip").is_file()
            out.mkdir(parents=True, exist_ok=True)
            train(cfg, out, command=f"runs/s19/quality.py {seed}", resume=resume, progress=False)
