"""PPO source training on OffroadNav: a typed config in, a run folder out, resumable to the same result.

- `config`: `TrainConfig` (what a run's result depends on) and `PPOConfig`; no heavy imports.
- `vec_env`: the training envs (subprocess workers, snapshots for exact resume, a close that cannot hang).
- `logs`: progress.csv / eval.csv, continued across resumes.
- `resume`: what a checkpoint holds beyond SB3's zip, and how a run comes back from it.
- `runs`: run folders: a new run's config (`new_config`), a resumed run's recorded one, finished runs.
- `sweep`: one run per (terrain, seed, friction), each in a child process, as tasks of runkit.sweep.
- `loop`: `train(cfg, out=None, ...)`, the loop with evaluation, checkpoints and stop signals (what
  `python -m offroad_sim.train` runs).
"""
