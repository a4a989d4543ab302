"""Scratch record (not a project command): benchmarks/results/train_quality/batch1024_400k.json and the docs table
from the run folders runs/s27/quality/<terrain>[-n1]-b<batch>-seed0 (scratch_s27/quality.py) and their
evaluations runs/s27/eval_<terrain>[-n1]-b<batch>.json (`python -m offroad_sim.evaluate ... --episodes 50 --json`).
Run from the repository root."""

import json
from pathlib import Path

ROOT = Path("runs/s27")
SESSION19 = json.loads(Path("benchmarks/results/train_quality/batch512_400k.json").read_text())["runs"]


def periodic(folder: Path) -> list[list[float]]:
    return [[int(r.split(",")[0]), float(r.split(",")[1])] for r in (folder / "eval.csv").read_text().split()[1:]]


if __name__ == "__main__":
    runs = {}
    for folder in sorted(p for p in (ROOT / "quality").iterdir() if (p / "summary.json").is_file()):
        parts = folder.name.split("-")
        terrain, n_envs = parts[0], 1 if "n1" in parts else 2
        batch = int(parts[-2][1:])
        evaluation = json.loads((ROOT / f"eval_{folder.name.removesuffix('-seed0')}.json").read_text())
        summary = json.loads((folder / "summary.json").read_text())
        config = json.loads((folder / "config.json").read_text())
        runs[folder.name] = {
            "command": f"python -m offroad_sim.train --terrain {terrain} --n-envs {n_envs} --timesteps 400000 "
                       f"--seed 0 --batch-size {batch}",
            "made_by": "runs/s27/quality.py (scratch_s27/quality.py): offroad_sim.training.loop.train with that "
                       "command's TrainConfig",
            "git_commit": config["git_commit"],
            "timesteps": summary["timesteps"],
            "wall_time_s": summary["wall_time_s"],
            "periodic_success": periodic(folder),
            "evaluation_50": {k: evaluation[k] for k in ("success_rate", "roll_mean", "pitch_mean", "time_mean")},
        }
        if folder.name in SESSION19:
            runs[folder.name]["equals_session19_run"] = (
                SESSION19[folder.name]["periodic_success"] == runs[folder.name]["periodic_success"]
                and SESSION19[folder.name]["evaluation"]["50"] == runs[folder.name]["evaluation_50"])
    record = {
        "question": "issue 16: own-terrain learning quality of PPO minibatch 1024 against 512 at equal env steps "
                    "(400,000), at --n-envs 2 and 1",
        "rule": "pre-registered: bba6117 (--n-envs 2) and the commit after it (--n-envs 1): 1024 within 3 points "
                "of 512 over 50 episodes on grass and concrete, seed 0",
        "evaluation": "python -m offroad_sim.evaluate --policy RUN/final_model.zip --terrain TERRAIN --episodes 50 "
                      "--json (reset seeds 0..49)",
        "wall_times": "not comparable: two (--n-envs 2) or four (--n-envs 1) runs shared the 2 cores",
        "runs": runs,
    }
    Path("benchmarks/results/train_quality/batch1024_400k.json").write_text(json.dumps(record, indent=1) + "\n")
    print("| run | success, 50 episodes | roll / pitch (deg), time (s) | first periodic 1.0 (20 episodes) |")
    print("|---|---|---|---|")
    for name, r in runs.items():
        e = r["evaluation_50"]
        first = next((s for s, v in r["periodic_success"] if v == 1.0), None)
        print(f"| {name} | {e['success_rate']:.2f} | {e['roll_mean']:.1f} / {e['pitch_mean']:.1f}, "
              f"{e['time_mean']:.1f} | {first} |")
