"""The README's commands that regenerate the shipped off-road sources train what the model cards say was trained
(the README once kept the grass source at 1,000,000 steps after the shipped one was trained for 400,000)."""

import json
import shlex
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECIPE_FLAGS = {"--terrain": None, "--n-envs": None, "--timesteps": None, "--seed": "0"}
"""The train flags that decide what is trained, with the CLI default of those that have a fixed one."""


def _recipe(command: str) -> dict[str, str | None]:
    words = shlex.split(command.split("#")[0])
    return {flag: words[words.index(flag) + 1] if flag in words else default for flag, default in RECIPE_FLAGS.items()}


def test_the_readme_regenerates_each_off_road_source_with_its_model_cards_recipe():
    readme = (ROOT / "README.md").read_text().splitlines()
    for source in ("concrete", "grass"):
        train = [line for line in readme if line.startswith("python -m offroad_sim.train")]
        (line,) = [line for line in train if f"--export policies/{source} " in line]
        card = json.loads((ROOT / "policies" / source / "model_card.json").read_text())
        assert _recipe(line) == _recipe(card["train_command"]), source
