"""The shipped LunarLander sources: complete model cards, outputs that match the recorded reference on any CPU,
same-machine determinism, and the paper's sanity-check weights (each source task, as a target, picks its own
source with weight >= 0.9).

Whole episodes are chaotic, so their returns are only compared on one machine (the same episode twice); across
machines the test compares network outputs on fixed observations
(tests/experiments/lunarlander/lunarlander_reference.py)."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

from lunarlander_reference import DATA, model_files, outputs, sha256  # noqa: E402

from experiments.lunarlander.context import load_sources, weights_table  # noqa: E402
from experiments.lunarlander.sources import evaluate_returns  # noqa: E402
from experiments.lunarlander.tasks import SOURCE_TASKS  # noqa: E402

ROOT = Path(__file__).resolve().parents[3] / "policies" / "lunarlander"
ALGORITHMS = ("td3", "dqn")
#: Tolerance on every recorded output (actions in [-1, 1], Q-values, predicted states): absolute, and relative
#: for large Q-values. Different CPUs move these float32 outputs by about 1e-6.
TOL = 1e-4
REGENERATE = "regenerate with `python tests/experiments/lunarlander/lunarlander_reference.py` after new sources"


@pytest.fixture(scope="module")
def reference():
    with np.load(DATA, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_cards_are_complete(algorithm):
    for source in load_sources(ROOT, algorithm):
        card = json.loads((ROOT / algorithm / source.name / "model_card.json").read_text())
        for key in ("command", "settings", "own_task_return", "versions", "git_commit", "network"):
            assert key in card, key
        assert card["network"]["hidden"] == list(source.model.policy.net_arch)  # the paper's or a recipe's
        assert len(card["own_task_episode_returns"]) == card["settings"]["eval_episodes"]
        # a few MB: the zoo TD3's [400, 300] actor and twin critics, their targets and Adam state take 6.0 MB
        assert (ROOT / algorithm / source.name / "model.zip").stat().st_size < 8_000_000


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_shipped_models_reproduce_the_recorded_outputs(algorithm, reference):
    meta = json.loads(str(reference["meta"]))
    sources = load_sources(ROOT, algorithm)
    for source in sources:
        for kind, path in model_files(ROOT, algorithm, source.name).items():
            assert sha256(path) == meta["sha256"][f"{algorithm}/{source.name}/{kind}"], f"{path} changed: {REGENERATE}"
    obs, actions = reference[f"{algorithm}_obs"], reference[f"{algorithm}_transition_actions"]
    assert obs.shape == (4 * 50 + 4, 8)
    got = outputs(sources, algorithm, obs, actions)
    for key, value in got.items():
        np.testing.assert_allclose(value, reference[f"{algorithm}_{key}"], rtol=TOL, atol=TOL, err_msg=key)
    if algorithm == "dqn":
        # The greedy action, wherever the recorded best Q-value leads the runner-up by more than the two could
        # move within the tolerance.
        q = reference["dqn_q_values"]
        top2 = np.sort(q, axis=-1)[..., -2:]
        clear = top2[..., 1] - top2[..., 0] > 2 * TOL * (1.0 + np.abs(top2).max(-1))
        assert clear.mean() > 0.9
        assert (got["q_values"].argmax(-1) == q.argmax(-1))[clear].all()


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_an_episode_is_bitwise_repeatable_on_this_machine(algorithm):
    source = load_sources(ROOT, algorithm)[0]
    task = SOURCE_TASKS[source.name]
    first = evaluate_returns(source.model, task, algorithm, episodes=1, seed=10_000)
    assert first == evaluate_returns(source.model, task, algorithm, episodes=1, seed=10_000)
    assert np.isfinite(first).all()


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_source_tasks_pick_their_own_source(algorithm):
    sources = load_sources(ROOT, algorithm)
    table = weights_table(sources, algorithm, targets=["a", "b", "c", "d"])
    for target, own in zip("abcd", SOURCE_TASKS, strict=True):
        weights = dict(zip(SOURCE_TASKS, table[target]["weights"], strict=True))
        assert weights[own] >= 0.9, (target, weights)
