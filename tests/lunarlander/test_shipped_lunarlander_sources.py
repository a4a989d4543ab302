"""The shipped LunarLander sources: they load, reproduce their model cards, and give the paper's sanity-check
weights (each source task, as a target, picks its own source with weight >= 0.9)."""

import json

import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

from benchmarks.lunarlander.context import load_sources, weights_table  # noqa: E402
from benchmarks.lunarlander.sources import evaluate_returns  # noqa: E402
from benchmarks.lunarlander.tasks import SOURCE_TASKS  # noqa: E402
from offroad_sim.constants import POLICIES_DIR  # noqa: E402

ROOT = POLICIES_DIR / "lunarlander"
ALGORITHMS = ("td3", "dqn")


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_cards_are_complete_and_the_first_episodes_reproduce(algorithm):
    for source in load_sources(ROOT, algorithm):
        card = json.loads((ROOT / algorithm / source.name / "model_card.json").read_text())
        for key in ("command", "settings", "own_task_return", "versions", "git_commit", "network"):
            assert key in card, key
        assert card["network"]["hidden"] == [96, 192, 96]
        assert (ROOT / algorithm / source.name / "model.zip").stat().st_size < 5_000_000
        task = SOURCE_TASKS[source.name]
        again = evaluate_returns(source.model, task, algorithm, episodes=2, seed=10_000)
        assert again == pytest.approx(card["own_task_episode_returns"][:2], abs=1e-3)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_source_tasks_pick_their_own_source(algorithm):
    sources = load_sources(ROOT, algorithm)
    table = weights_table(sources, algorithm, targets=["a", "b", "c", "d"])
    for target, own in zip("abcd", SOURCE_TASKS, strict=True):
        weights = dict(zip(SOURCE_TASKS, table[target]["weights"], strict=True))
        assert weights[own] >= 0.9, (target, weights)
