"""Scratch record (not a project command): benchmarks/results/train_quality/batch512_400k.json and the docs table
from the run folders runs/s19/quality/<terrain>-b<batch>-seed<seed> and their evaluations
runs/s19/quality/eval-<terrain>-b<batch>-seed<seed>-<episodes>.json (python -m offroad_sim.evaluate ... --json)."""
import json
from pathlib import Path

ROOT = Path("runs/s19/quality")
runs = {}
for folder in sorted(p for p in ROOT.iterdir() if p.is_dir() and (p / "summary.json").is_file()):
    terrain, batch, seed = folder.name.split("-")
    config = json.loads((folder / "config.json").read_text())
    evals = {}
    for n in (50, 200):
        path = ROOT / f"eval-{folder.name}-{n}.json"
        if path.is_file():
            e = json.loads(path.read_text())
            evals[n] = {k: e[k] for k in ("success_rate", "roll_mean", "pitch_mean", "time_mean")}
    runs[folder.name] = {
        "command": f"python -m offroad_sim.train --terrain {terrain} --n-envs 2 --timesteps 400000 --seed {seed[4:]} "
                   f"--batch-size {batch[1:]}",
        "made_by": "runs/s19/quality.py (scratch_s19/quality.py): offroad_sim.training.loop.train with that "
                   "command's TrainConfig",
        "git_commit": config["git_commit"],
        "timesteps": json.loads((folder / "summary.json").read_text())["timesteps"],
        "wall_time_s": json.loads((folder / "summary.json").read_text())["wall_time_s"],
        "periodic_success": [[int(r.split(",")[0]), float(r.split(",")[1])]
                             for r in (folder / "eval.csv").read_text().split()[1:]],
        "evaluation": evals,
    }
record = {
    "question": "issue 16: own-terrain learning quality of PPO minibatch 512 against the recipe's 256 at equal env "
                "steps (400,000, --n-envs 2)",
    "rule": "pre-registered in commit ceb3cb2 for seed 0: 512 replaces 256 iff within 3 points over 50 episodes on "
            "grass and concrete; seed 1 (concrete) was run after the seed-0 results",
    "evaluation": "python -m offroad_sim.evaluate --policy RUN/final_model.zip --terrain TERRAIN --episodes N --json "
                  "(reset seeds 0..N-1)",
    "wall_times": "beside the two TD3 study processes on the 2 cores",
    "runs": runs,
}
Path("benchmarks/results/train_quality/batch512_400k.json").write_text(json.dumps(record, indent=1) + "\n")
print("| run | success, 50 episodes | success, 200 episodes | roll / pitch (deg), time (s), 200 episodes |")
print("|---|---|---|---|")
for name, r in runs.items():
    e50, e200 = r["evaluation"].get(50), r["evaluation"].get(200)
    print(f"| {name} | {e50['success_rate']:.2f} | {e200['success_rate']:.3f} | "
          f"{e200['roll_mean']:.1f} / {e200['pitch_mean']:.1f}, {e200['time_mean']:.1f} |")
