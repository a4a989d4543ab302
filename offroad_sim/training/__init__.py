"""PPO source training on OffroadNav: a typed config in, a run folder out, resumable to the same result.

- `config`: `TrainConfig` (what a run's result depends on) and `PPOConfig`; no heavy imports.
- `vec_env`: the training envs (subprocess workers, snapshots for exact resume, a close that cannot hang).
- `logs`: progress.csv / eval.csv, continued across resumes.
- `resume`: what a checkpoint holds beyond SB3's zip, and how a run comes back from it.
- `loop`: `train(cfg, out, ...)`, the loop with evaluation, checkpoints and stop signals.
"""
