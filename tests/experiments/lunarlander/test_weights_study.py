"""experiments.lunarlander.weights_study and sk_matrix: the temperature rule, the intervals, the SK diagonal."""

import math

import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

from experiments.lunarlander import sk_matrix, weights_study  # noqa: E402
from experiments.lunarlander.context import context_seed  # noqa: E402
from experiments.lunarlander.tasks import OWN_TARGET, SOURCE_TASKS, TARGET_TASKS  # noqa: E402


def calibration_with_margin(margin: float, seeds: int = 3) -> dict:
    """Every calibration task: its nearest source's error 0, the other three `margin`."""
    names = list(SOURCE_TASKS)
    rows = {}
    for task, own in weights_study.CALIBRATION_TASKS.items():
        errors = [[0.0 if n == own else margin for n in names] for _ in range(seeds)]
        rows[task] = {"errors": errors, "paper_errors": errors}
    return rows


def test_the_temperature_rule_picks_the_largest_grid_value_that_identifies_every_neighbour_or_none():
    # w_own = 1 / (1 + 3 exp(-margin / T)) >= 0.9  <=>  T <= margin / ln 27
    for margin in (0.05, 0.5, 2.0):
        limit = margin / math.log(27)
        expected = max(t for t in weights_study.TEMPERATURE_GRID if t <= limit)
        assert weights_study.choose_temperature(calibration_with_margin(margin)) == expected
    # no temperature tells tied sources apart: none is chosen
    assert weights_study.choose_temperature(calibration_with_margin(0.0)) is None


def test_calibration_tasks_are_held_out_and_next_to_their_source():
    from experiments.lunarlander.tasks import target_task

    named = set(TARGET_TASKS.values())
    for task, own in weights_study.CALIBRATION_TASKS.items():
        g, w = target_task(task)
        assert (g, w) not in named
        distances = {n: math.hypot((g - sg) / 5, (w - sw) / 10) for n, (sg, sw) in SOURCE_TASKS.items()}
        assert min(distances, key=distances.get) == own and distances[own] <= 0.15


def test_weight_intervals_bracket_the_seed_mean_and_collapse_on_identical_seeds():
    errors = [[0.1, 0.5, 0.9, 1.3], [0.2, 0.4, 0.9, 1.3], [0.4, 0.2, 0.9, 1.3]]
    intervals = weights_study.weight_intervals(errors, 0.1)
    means = weights_study.seed_weights(errors, 0.1).mean(axis=0)
    assert [i.mean for i in intervals] == pytest.approx(means)
    assert sum(i.mean for i in intervals) == pytest.approx(1.0)
    assert all(i.low <= i.mean <= i.high for i in intervals)
    same = weights_study.weight_intervals([errors[0]] * 4, 0.1)
    assert all(i.low == pytest.approx(i.high) for i in same)


def test_context_seeds_differ_for_every_target_and_seed_and_keep_seed_zero():
    names = list(TARGET_TASKS) + list(weights_study.CALIBRATION_TASKS) + ["-7.5,4"]
    seeds = [context_seed(n, s) for n in names for s in range(10)]
    assert len(set(seeds)) == len(seeds)
    assert [context_seed(n, 0) for n in TARGET_TASKS] == list(range(len(TARGET_TASKS)))


def test_the_sk_diagonal_asks_whether_each_source_is_best_on_its_own_task():
    def cell(mean):
        return {"mean": mean, "std": 0.0, "solved_fraction": 0.0, "episodes": 1}

    matrix = {s: {t: cell(10.0 if OWN_TARGET[t] == s else 0.0) for t in "abcd"} for s in SOURCE_TASKS}
    assert sk_matrix.diagonal(matrix) == {"a": True, "b": True, "c": True, "d": True}
    matrix["T3"]["a"] = cell(20.0)
    assert sk_matrix.diagonal(matrix) == {"a": False, "b": True, "c": True, "d": True}
    assert "**20 (0%)**" in sk_matrix.format_matrix(matrix)
    assert len(sk_matrix.format_matrix(matrix).splitlines()) == 2 + 4


def test_the_diagonal_margins_pair_the_episodes_and_decide_only_when_every_interval_clears_zero():
    noise = [(-1.0) ** k * (k % 7) for k in range(200)]  # shared by every source: pairing cancels it

    def returns(own_lead: float, t2_on_a: float) -> dict:
        rows = {
            s: {t: [x + (own_lead if OWN_TARGET[t] == s else 0.0) for x in noise] for t in "abcd"} for s in SOURCE_TASKS
        }
        rows["T2"]["a"] = [x + t2_on_a for x in noise]
        return rows

    margins = sk_matrix.diagonal_margins(returns(5.0, 0.0))
    assert {t: m["verdict"] for t, m in margins.items()} == dict.fromkeys("abcd", "supported")
    # the paired difference of two sources with the same episode noise is exact, with a zero-width interval
    assert margins["a"]["own"] == "T1" and margins["a"]["minus"]["T2"] == {
        "mean": 5.0,
        "low": 5.0,
        "high": 5.0,
        "n": 200,
        "level": 0.95,
    }
    assert sk_matrix.diagonal_margins(returns(5.0, 5.0))["a"]["verdict"] == "undecided"  # an exact tie
    tied = returns(5.0, 0.0)
    tied["T2"]["a"] = [x + 5.0 + (3.0 if k % 2 else -3.0) for k, x in enumerate(noise)]  # a noisy tie
    assert sk_matrix.diagonal_margins(tied)["a"]["verdict"] == "undecided"
    assert sk_matrix.diagonal_margins(returns(5.0, 6.0))["a"]["verdict"] == "contradicted"
    record = sk_matrix.summary(returns(5.0, 6.0), 200, 300_000)
    assert record["own_source_best"]["a"] is False and record["reset_seeds"] == "300000..300199"
    assert "T1 - T2 -1.0 [-1.0, -1.0]" in sk_matrix.format_margins(record["diagonal_margins"])
    # targets other than a..d have no own source: no margin
    assert sk_matrix.diagonal_margins({s: {"i": noise} for s in SOURCE_TASKS}) == {}


@pytest.mark.parametrize("algorithm", ["td3", "dqn"])
def test_the_shipped_temperature_is_the_rules_choice_on_the_recorded_calibration(algorithm):
    import json
    from pathlib import Path

    from experiments.lunarlander import settings

    folder = Path(__file__).resolve().parents[3] / "benchmarks/results/lunarlander/weights"
    calibration = json.loads((folder / f"calibrate_{algorithm}.json").read_text())
    assert calibration["reduction"] == settings.REDUCTION
    assert set(calibration["errors"]) == set(weights_study.CALIBRATION_TASKS)
    chosen = weights_study.choose_temperature(calibration["errors"])
    assert chosen == calibration["chosen_temperature"] == settings.TEMPERATURES[algorithm]
