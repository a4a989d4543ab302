"""The README's commands that regenerate the shipped off-road sources train what the model cards say was trained,
with the minibatch the cards record (a card's command records its minibatch in the card's `ppo`)."""

import json
import shlex
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECIPE_FLAGS = {"--terrain": None, "--n-envs": None, "--timesteps": None, "--seed": "0", "--batch-size": None}
"""The train flags that decide what is trained, with the CLI default of those that have a fixed one."""


def _recipe(command: str, batch_size: int | None = None) -> dict[str, str | None]:
    """The values of RECIPE_FLAGS in `command`; `batch_size` where it gives no --batch-size (a model card's
    command records its minibatch in the card's `ppo`, the recipe's default when it ran)."""
    words = shlex.split(command.split("#")[0])
    defaults = {**RECIPE_FLAGS, "--batch-size": None if batch_size is None else str(batch_size)}
    return {flag: words[words.index(flag) + 1] if flag in words else default for flag, default in defaults.items()}


def test_the_readme_regenerates_each_off_road_source_with_its_model_cards_recipe():
    readme = (ROOT / "README.md").read_text().splitlines()
    for source in ("concrete", "grass"):
        train = [line for line in readme if line.startswith("python -m offroad_sim.train")]
        (line,) = [line for line in train if f"--export policies/{source} " in line]
        card = json.loads((ROOT / "policies" / source / "model_card.json").read_text())
        assert _recipe(line) == _recipe(card["train_command"], card["ppo"]["batch_size"]), source
