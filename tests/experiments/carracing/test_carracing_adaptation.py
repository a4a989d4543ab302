"""experiments.carracing's adaptation study: tiny runs of every method, skip and rerun, refusals, the report."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

from experiments.carracing import adaptation, adaptation_report  # noqa: E402
from experiments.carracing.adaptation import AdaptationSettings, RunSpec, run_one  # noqa: E402
from experiments.carracing.adaptation_cli import add_commands  # noqa: E402
from experiments.carracing.settings import SOURCE_PPO  # noqa: E402
from runkit.errors import UsageError  # noqa: E402

REPO_DIR = Path(__file__).resolve().parents[3]
SOURCES = REPO_DIR / "policies" / "carracing"
#: Two envs x 32 steps per rollout, two rollouts, 100-step episodes: a run of about a second.
TINY = AdaptationSettings(timesteps=128, eval_every=64, eval_episodes=1, final_eval_episodes=2, context_steps=300,
                          n_envs=2, ppo=replace(SOURCE_PPO, n_steps=32, batch_size=64), episode_steps=100)  # fmt: skip


def without_seconds(record: dict) -> dict:
    return {k: v for k, v in record.items() if k not in ("seconds", "eval_seconds")}


@pytest.fixture(scope="module")
def study_out(tmp_path_factory) -> Path:
    """A tiny study on target c: every method, seed 0, SK and the report."""
    out = tmp_path_factory.mktemp("study")
    adaptation_report.run_study(["c"], list(adaptation.METHODS), [0], TINY, SOURCES, out, jobs=1)
    return out


def test_every_method_writes_its_run_and_a_rerun_skips_it(study_out):
    for method in adaptation.METHODS:
        path = RunSpec("c", method, 0).path(study_out)
        record = json.loads(path.read_text())
        assert record["settings"] == TINY.record() and record["env_steps"] == TINY.timesteps
        assert [step for step, _ in record["curve"]] == [0, 64, 128]
        assert len(record["final"]["returns"]) == TINY.final_eval_episodes
        assert (record["weights"] is None) == (method == "LfS") and (record["sources"] is None) == (method == "LfS")
        mtime = path.stat().st_mtime_ns
        assert run_one(RunSpec("c", method, 0), TINY, SOURCES, study_out) == record
        assert path.stat().st_mtime_ns == mtime
    context = json.loads(adaptation.context_path(study_out, "c", 0).read_text())
    carol_run = json.loads(RunSpec("c", "CARoL", 0).path(study_out).read_text())
    assert carol_run["context_weights"] == context["weights"] and math.isclose(sum(context["weights"]), 1.0)
    assert json.loads(RunSpec("c", "PD", 0).path(study_out).read_text())["weights"] == [0.3333] * 3


def test_every_method_starts_from_the_same_policy_on_the_same_episodes(study_out):
    starts = {json.loads(RunSpec("c", m, 0).path(study_out).read_text())["curve"][0][1] for m in adaptation.METHODS}
    assert len(starts) == 1


KILLED_CHILD = """
import sys
from experiments.carracing import adaptation
from experiments.carracing.adaptation import AdaptationSettings, RunSpec, run_one
from runkit.ppo import PPOHyperparameters

evaluate = adaptation.evaluate

def announced(*args, **kwargs):
    result = evaluate(*args, **kwargs)
    print("evaluated", flush=True)
    return result

adaptation.evaluate = announced
run_one(RunSpec("c", "CARoL", 1), {settings!r}, adaptation.Path(sys.argv[1]), adaptation.Path(sys.argv[2]))
"""


def test_a_run_killed_by_sigkill_reruns_to_the_uninterrupted_record(tmp_path):
    import subprocess
    import sys

    settings, spec = replace(TINY, timesteps=640), RunSpec("c", "CARoL", 1)
    code = KILLED_CHILD.format(settings=settings)
    child = subprocess.Popen([sys.executable, "-c", code, str(SOURCES), str(tmp_path / "killed")], cwd=REPO_DIR,
                             stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert child.stdout is not None
    for _ in range(3):  # the start, then two of the ten rollouts
        assert child.stdout.readline().strip() == "evaluated"
    child.kill()
    child.wait()
    assert not spec.path(tmp_path / "killed").exists()
    rerun = run_one(spec, settings, SOURCES, tmp_path / "killed")
    assert without_seconds(rerun) == without_seconds(run_one(spec, settings, SOURCES, tmp_path / "fresh"))


def test_changed_settings_are_refused(study_out):
    other = replace(TINY, eval_episodes=2)
    path = RunSpec("c", "LfS", 0).path(study_out)
    mtime = path.stat().st_mtime_ns
    with pytest.raises(UsageError, match="other settings"):
        run_one(RunSpec("c", "LfS", 0), other, SOURCES, study_out)
    with pytest.raises(UsageError, match="other"):
        adaptation.study(["c"], ["LfS"], [0], other, SOURCES, study_out, jobs=1)
    assert path.stat().st_mtime_ns == mtime


def test_a_new_seed_or_method_with_other_settings_is_refused_and_a_mixed_study_not_reported(study_out, tmp_path):
    other = replace(TINY, eval_episodes=2)
    with pytest.raises(UsageError, match="other settings"):  # seed 1 is new, but seed 0's runs differ
        adaptation.study(["c"], ["LfS"], [1], other, SOURCES, study_out, jobs=1)
    assert not RunSpec("c", "LfS", 1).path(study_out).exists()
    mixed = tmp_path / "mixed"
    for seed, settings in ((0, TINY), (1, other)):
        spec = RunSpec("c", "LfS", seed)
        spec.path(mixed).parent.mkdir(parents=True, exist_ok=True)
        record = json.loads(RunSpec("c", "LfS", 0).path(study_out).read_text())
        spec.path(mixed).write_text(json.dumps({**record, "seed": seed, "settings": settings.record()}))
    with pytest.raises(UsageError, match="other settings than the other runs"):
        adaptation_report.load_runs(mixed)


def test_the_curve_evaluation_is_no_larger_than_the_final_one():
    with pytest.raises(ValueError, match="eval_episodes must be at most final_eval_episodes"):
        replace(TINY, eval_episodes=3)


def test_settings_must_be_whole_rollouts():
    with pytest.raises(ValueError, match="whole rollouts"):
        replace(TINY, timesteps=100)
    with pytest.raises(ValueError, match="whole rollouts"):
        AdaptationSettings(eval_every=5_000)


def test_episode_limit_is_the_tasks():
    from experiments.carracing.env import EPISODE_STEPS

    assert adaptation.EPISODE_STEPS == EPISODE_STEPS == AdaptationSettings().episode_steps


def test_t_interval_equals_a_hand_computation():
    mean, low, high = adaptation_report.t_interval([1.0, 2.0, 3.0, 4.0, 5.0])
    half = 2.7764451051977987 * math.sqrt(2.5) / math.sqrt(5)  # t_{0.975, 4} x s / sqrt(n), s^2 = 2.5
    assert mean == 3.0 and low == pytest.approx(3.0 - half, abs=1e-12) and high == pytest.approx(3.0 + half, abs=1e-12)
    assert adaptation_report.t_interval([7.0]) == (7.0, None, None)


def test_summary_rows_and_paired_differences_on_known_runs():
    def record(method, seed, values, final):
        settings = {"timesteps": 8, "eval_episodes": 2}
        curve = [[2 * i, v] for i, v in enumerate(values)]
        return {"target": "c", "method": method, "seed": seed, "settings": settings, "env_steps": 8, "curve": curve,
                "final": {"mean": final}}  # fmt: skip

    runs = {"c": {"CARoL": [record("CARoL", s, [0, s, 2 * s, 3 * s, 4 * s], 10 + s) for s in range(3)],
                  "PD": [record("PD", s, [0, 0, 0, 0, s], 5) for s in range(3)]}}  # fmt: skip
    rows = {(r["method"], r["budget"]): r for r in adaptation_report.summary_rows(runs)}
    assert rows[("CARoL", 0.25)]["env_steps"] == 2 and rows[("CARoL", 0.5)]["env_steps"] == 4
    mean, low, high = adaptation_report.t_interval([0.0, 2.0, 4.0])
    assert (rows[("CARoL", 0.5)]["mean"], rows[("CARoL", 0.5)]["ci_low"]) == (round(mean, 2), round(low, 2))
    assert rows[("CARoL", "final")]["mean"] == 11 and rows[("CARoL", "final")]["n_seeds"] == 3
    sk = {"c": {"T1": {"mean": 4.0, "returns": [1.0, 3.0, 8.0]}, "T2": {"mean": 2.0, "returns": [2.0, 2.0, 2.0]}}}
    diffs = {(d["difference"], d["budget"]): d for d in adaptation_report.differences(runs, sk)}
    final = diffs[("CARoL - PD", "final")]  # differences 5, 6, 7: mean 6, s 1, t_{0.975, 2} = 4.303
    assert final["mean"] == 6 and final["low"] == round(6 - 4.302653 / math.sqrt(3), 2) and final["n_seeds"] == 3
    assert final["verdict"] == "supported"
    assert diffs[("CARoL - best SK", "final")]["mean"] == 7  # T1's final SK: 11 - 4
    assert diffs[("CARoL - best SK", 1.0)]["mean"] == 4 - 2  # T1 on the curve's 2 episodes: 8 - 2 (seed mean 4)
    assert ("CARoL+ - CARoL", "final") not in diffs


def test_report_writes_the_summary_and_the_figure(study_out):
    summary = json.loads((study_out / adaptation_report.SUMMARY_FILE).read_text())
    assert {r["method"] for r in summary["rows"]} == set(adaptation.METHODS)
    assert {(r["target"], r["n_seeds"]) for r in summary["rows"]} == {("c", 1)}
    assert {d["verdict"] for d in summary["differences"]} == {"undecided"}  # one seed decides nothing
    assert (study_out / adaptation_report.CURVES_FILE).stat().st_size > 0
    sk = json.loads((study_out / adaptation.SK_FILE).read_text())
    assert set(sk["targets"]["c"]) == {"T1", "T2", "T3"}
    assert all(len(row["returns"]) == TINY.final_eval_episodes for row in sk["targets"]["c"].values())


@pytest.fixture
def adapt_main(monkeypatch):
    """`main(argv)` of a parser holding the compare and curves subcommands, run from the repository."""
    from experiments.cli import experiment_parser, run_command

    def main(argv):
        parser, sub = experiment_parser("carracing", "the adaptation study")
        add_commands(sub)
        return run_command(parser, argv)

    monkeypatch.chdir(REPO_DIR)
    return main


@pytest.mark.parametrize(
    "argv, says",
    [
        (["compare", "--targets", "z"], "unknown target"),
        (["compare", "--targets", "-0.5"], "friction"),
        (["compare", "--targets", "nan"], "friction"),
        (["compare", "--targets", "a", "a"], "twice"),
        (["compare", "--methods", "MAML"], "invalid choice"),
        (["compare", "--seeds", "-1"], "non-negative"),
        (["compare", "--timesteps", "50000"], "multiple"),
        (["compare", "--eval-every", "0"], "positive"),
        (["compare", "--jobs", "0"], "positive"),
        (["compare", "--sources", "no/such/folder"], "--sources"),
    ],
)
def test_bad_compare_input_is_one_line_and_writes_nothing(refusal, adapt_main, tmp_path, argv, says):
    out = tmp_path / "study"
    err = refusal(adapt_main, [*argv, "--out", str(out)])
    assert says in err
    assert not out.exists()


def test_compare_refuses_sources_without_a_policy_and_curves_without_runs(refusal, adapt_main, tmp_path):
    (tmp_path / "sources" / "T1").mkdir(parents=True)
    err = refusal(adapt_main, ["compare", "--sources", str(tmp_path / "sources"), "--out", str(tmp_path / "o")])
    assert "model.zip" in err and not (tmp_path / "o").exists()
    (tmp_path / "empty").mkdir()
    assert "no finished" in refusal(adapt_main, ["curves", "--out", str(tmp_path / "empty")])
    assert list((tmp_path / "empty").iterdir()) == []


def test_compare_refuses_a_study_made_with_other_settings(refusal, adapt_main, study_out):
    before = {p: p.stat().st_mtime_ns for p in study_out.rglob("*") if p.is_file()}
    err = refusal(adapt_main, ["compare", "--targets", "c", "--seeds", "0", "--out", str(study_out)])
    assert "other settings" in err
    assert {p: p.stat().st_mtime_ns for p in study_out.rglob("*") if p.is_file()} == before


def test_curves_rebuilds_the_report(run_main, adapt_main, study_out):
    (study_out / adaptation_report.SUMMARY_FILE).unlink()
    assert run_main(adapt_main, ["curves", "--out", str(study_out)]).code == 0
    rows = json.loads((study_out / adaptation_report.SUMMARY_FILE).read_text())["rows"]
    assert np.all([r["n_seeds"] == 1 for r in rows])
