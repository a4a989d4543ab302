"""LunarLander online: the task switch mid-episode, online vs fixed weights on the shipped TD3 sources, the
`online` subcommand with a tiny budget."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

from experiments.lunarlander.__main__ import main  # noqa: E402
from experiments.lunarlander.context import load_sources  # noqa: E402
from experiments.lunarlander.env import make_lunar_lander  # noqa: E402
from experiments.lunarlander.online import SwitchingTask, run_scenario  # noqa: E402
from experiments.lunarlander.tasks import SOURCE_TASKS  # noqa: E402

ROOT = Path(__file__).resolve().parents[3] / "policies" / "lunarlander"


def test_the_task_switches_at_the_step_and_the_reset_restores_it():
    env = SwitchingTask(make_lunar_lander(*SOURCE_TASKS["T1"], continuous=True), SOURCE_TASKS["T4"], 3)
    for _ in range(2):
        env.reset(seed=0)
        lander = env.unwrapped
        for step in range(5):
            env.step(np.zeros(2, dtype=np.float32))
            switched = step >= 3
            assert tuple(lander.world.gravity)[1] == pytest.approx(-10.0 if switched else -5.0)
            assert lander.constant_wind == (10.0 if switched else 0.0)


def test_online_weights_follow_the_switch_and_fixed_ones_do_not():
    sources = load_sources(ROOT, "td3")
    results = run_scenario(sources, "gravity", 2, 40, 0.1, 10.0)
    for online, fixed in zip(results["online"], results["fixed"], strict=True):
        assert online.seed == fixed.seed and online.switched
        assert online.latency is not None and fixed.latency is None
        assert all(0.0 <= w <= 1.0 for w in online.new_weight)
        assert len(set(fixed.new_weight[41:])) == 1  # frozen after the first 40 steps


def test_the_online_subcommand_writes_its_report(tmp_path, capsys):
    out = tmp_path / "online.json"
    code = main(["online", "--scenarios", "wind", "--episodes", "2", "--switch-step", "30", "--json", str(out)])
    assert code in (0, None)
    report = json.loads(out.read_text())
    wind = report["scenarios"]["wind"]
    assert wind["tasks"] == ["T2", "T4"] and wind["online"]["return"]["n"] == 2
    assert wind["online - fixed return"]["verdict"] in ("supported", "contradicted", "undecided")
    with pytest.raises(SystemExit) as err:
        main(["online", "--episodes", "2", "--json", str(out)])
    assert err.value.code == 2


def test_the_summary_reads_its_verdict_from_the_paired_t_interval():
    from experiments.lunarlander.online import Episode, summary

    def episodes(returns):
        return [Episode(k, r, True, None, []) for k, r in enumerate(returns)]

    fixed = episodes([0.0, 0.0, 0.0])
    for online, expected in (([5.0, 6.0, 7.0], "supported"), ([-5.0, -6.0, -7.0], "contradicted"),
                             ([-1.0, 0.0, 2.0], "undecided")):  # fmt: skip
        found = summary({"online": episodes(online), "fixed": fixed})["online - fixed return"]
        assert found["verdict"] == expected and found["interval"]["mean"] == pytest.approx(np.mean(online))
    assert summary({"online": episodes([1.0]), "fixed": episodes([0.0])})["online - fixed return"] == {
        "interval": None,
        "verdict": "undecided",
    }  # one episode: no interval
