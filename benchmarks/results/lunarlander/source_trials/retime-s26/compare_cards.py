"""Each re-timed source's card against the shipped card of the same command (session 26).

Prints train_seconds, the own-task figures, and the first learning-curve point where the two cards differ.
Run from the repository root (the re-timed cards lie beside this script):
    python3 benchmarks/results/lunarlander/source_trials/retime-s26/compare_cards.py
"""

import json
from pathlib import Path

HERE = Path(__file__).parent


def main() -> None:
    for card_path in sorted(HERE.glob("*.model_card.json")):
        algorithm, task = card_path.name.split(".")[0].split("-")[:2]
        new = json.loads(card_path.read_text())
        old = json.loads(Path(f"policies/lunarlander/{algorithm}/{task}/model_card.json").read_text())
        same_settings = new["settings"] == old["settings"]
        first_diff = next((n["steps"] for n, o in zip(new["learning_curve"], old["learning_curve"], strict=False)
                           if (n["mean"], n["solved_fraction"]) != (o["mean"], o["solved_fraction"])), None)
        print(json.dumps({
            "source": f"{algorithm} {task}", "same_settings": same_settings,
            "train_seconds": new["train_seconds"], "shipped_card_train_seconds": old["train_seconds"],
            "own_task": new["own_task_return"], "shipped_own_task": old["own_task_return"],
            "kept_steps": new["shipped_steps"], "shipped_kept_steps": old["shipped_steps"],
            "shipped_resumed_from_steps": old.get("resumed_from_steps"),
            "first_curve_point_that_differs": first_diff,
            "first_points (new / shipped)": [(n["steps"], n["mean"], o["mean"]) for n, o in
                                             zip(new["learning_curve"][:3], old["learning_curve"][:3],
                                                 strict=True)],
        }))


if __name__ == "__main__":
    main()
