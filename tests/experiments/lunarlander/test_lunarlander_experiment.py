"""experiments.lunarlander: task grid, report arithmetic, CLI errors and the --quick end-to-end run."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

from experiments.lunarlander import report  # noqa: E402
from experiments.lunarlander.tasks import PAPER_WEIGHTS, SOURCE_TASKS, TARGET_TASKS, in_source_hull  # noqa: E402

REPO_DIR = Path(__file__).resolve().parents[3]


def cli(*args: str, cwd=REPO_DIR) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "experiments.lunarlander", *args], cwd=cwd, capture_output=True, text=True, timeout=600
    )


@pytest.fixture
def lunarlander_main(monkeypatch):
    """The command's `main`, with the working folder at the repository root (its default paths are relative)."""
    from experiments.lunarlander.__main__ import main

    monkeypatch.chdir(REPO_DIR)
    return main


@pytest.fixture
def lunarlander(run_main, lunarlander_main):
    """`lunarlander(*args)`: `python -m experiments.lunarlander ARGS` run in this process, as a CommandResult
    (`cli` and tests/reliability cover the interpreter boundary)."""
    return lambda *args: run_main(lunarlander_main, args)


@pytest.fixture
def refused(refusal, lunarlander_main):
    """`refused(*args)`: the one-line error of `python -m experiments.lunarlander ARGS`, refused before any work
    (the `refusal` fixture's checks), run in this process."""
    return lambda *args: refusal(lunarlander_main, args)


def test_task_grid_matches_the_paper():
    assert SOURCE_TASKS == {"T1": (-5, 0), "T2": (-10, 0), "T3": (-5, 10), "T4": (-10, 10)}
    assert [TARGET_TASKS[t] for t in "abcd"] == list(SOURCE_TASKS.values())
    assert [t for t in TARGET_TASKS if not in_source_hull(TARGET_TASKS[t])] == ["e", "i", "j"]
    for row in PAPER_WEIGHTS.values():
        assert sum(row) == pytest.approx(1.0, abs=0.011)  # Table III is rounded to 2 decimals


def test_targets_are_named_or_written_out_as_g_and_wind():
    from experiments.lunarlander.tasks import ordered_targets, target_name, target_task

    assert target_task("f") == (-6.0, 9.0)
    assert target_task("-7.5,4") == (-7.5, 4.0)
    assert target_name(" -7.50, 4.0 ") == "-7.5,4" == target_name("-7.5,4")  # one name, one run folder
    assert target_name("c") == "c"
    for bad, message in [
        ("moon", "expected a target a..j"),
        ("-7.5", "expected a target"),
        ("1,2,3", "expected"),
        ("-12,4", "gravity"),
        ("0,4", "gravity"),
        ("-5,nan", "wind"),
        ("-5,21", "wind"),
    ]:
        with pytest.raises(ValueError, match=message):
            target_name(bad)
    assert ordered_targets({"-7.5,4", "j", "-11,0", "a"}) == ["a", "j", "-11,0", "-7.5,4"]


def test_weights_on_a_written_out_target_match_the_same_named_target():
    from experiments.lunarlander import context
    from experiments.lunarlander.commands import build_parser

    args = build_parser().parse_args(["weights", "--targets", "-6,9", "f"])  # a negative gravity is a value
    assert args.targets == ["-6,9", "f"]
    sources = context.load_sources(REPO_DIR / "policies" / "lunarlander", "td3")
    table = context.weights_table(sources, "td3", steps=300, targets=["-6,9", "f"])
    assert table["-6,9"]["task"] == table["f"]["task"] == [-6.0, 9.0]
    assert table["-6,9"]["paper_weights"] is None and table["f"]["paper_weights"] is not None
    assert table["-6,9"]["weights"] != table["f"]["weights"]  # its own context seed
    assert table["-6,9"]["top_source"] == table["f"]["top_source"]  # the same task picks the same source
    again = context.weights_table(sources, "td3", steps=300, targets=["-6,9"])
    assert again["-6,9"] == table["-6,9"]  # a target's context does not depend on the others asked for


def record(method: str, seed: int, curve: list[float], final: float) -> dict:
    return {
        "target": "f",
        "method": method,
        "seed": seed,
        "curve": [[1000 * k, v] for k, v in enumerate(curve)],
        "final": {"mean": final},
    }


def test_summary_arithmetic_on_known_curves():
    runs = {
        "f": {
            "CARoL": [record("CARoL", 0, [0, 80, 100], 100), record("CARoL", 1, [0, 60, 120], 120)],
            "LfS": [record("LfS", 0, [-200, -100, 0], 10), record("LfS", 1, [-200, -50, 50], 30)],
        }
    }
    sk = {"f": {"T1": {"mean": 100.0}, "T3": {"mean": 50.0}}}
    s = report.summarise(runs, sk)["f"]
    assert s["level"] == 80.0  # best SK minus 20 %
    assert report.sk_level(-50.0) == -60.0  # below a negative best SK, too
    carol, lfs = s["methods"]["CARoL"], s["methods"]["LfS"]
    assert carol["final"]["mean"] == 110.0 and carol["final_std"] == 10.0 and carol["final"]["n"] == 2
    assert 100.0 <= carol["final"]["low"] <= carol["final"]["high"] <= 120.0
    assert carol["steps_to_level"] == 2000  # seed-mean curve 0, 70, 110: first >= 80 at the third checkpoint
    assert lfs["steps_to_level"] is None
    assert carol["auc"]["mean"] == pytest.approx(np.mean([0, 80, 100, 0, 60, 120]), abs=0.05)
    # Paired by seed: the final differs by +90 on both seeds, so its interval is the point +90.
    final = s["paired"]["CARoL - LfS"]["final"]
    assert (final["mean"], final["low"], final["high"]) == (90.0, 90.0, 90.0)
    assert s["claims"] == {"C4 CARoL auc vs LfS": "undecided"}  # 2 seeds: too few for a verdict


def test_claims_read_the_paired_interval_seed_by_seed():
    # LfS ran seeds 0-6; CARoL seeds 1-5, below LfS on each (AUC); CARoL+ seeds 0-4, above LfS on four of them and
    # below on one: undecided although its mean is higher (+20). CARoL is also below on seeds 1-2 of a second target,
    # where two shared seeds are too few for a verdict.
    lfs = [record("LfS", k, [0, 0], 500 if k == 5 else 0) for k in range(7)]
    carol = [record("CARoL", k, [-50 - 10 * k, -50 - 10 * k], 0) for k in range(1, 6)]
    plus = [record("CARoL+", k, [0, 0], -300 if k == 4 else 100) for k in range(5)]
    runs = {"f": {"CARoL+": plus, "LfS": lfs, "CARoL": carol}, "g": {"LfS": lfs, "CARoL": carol[:2]}}
    summary = report.summarise(runs, {})
    s = summary["f"]
    assert s["claims"] == {"C4 CARoL auc vs LfS": "contradicted", "C5 CARoL+ final vs LfS": "undecided"}
    assert s["paired"]["CARoL - LfS"]["auc"]["n"] == 5  # only the seeds both methods ran (1-5)
    assert s["paired"]["CARoL+ - LfS"]["final"]["mean"] == 20.0  # (4 x 100 - 300) / 5
    assert summary["g"]["claims"] == {"C4 CARoL auc vs LfS": "undecided"}
    text = report.format_summary(summary, {})
    assert "C5 CARoL+ final vs LfS: undecided" in text and "| -80 [-92, -68] |" in text


def test_missing_sources_is_a_clear_error(tmp_path, refused):
    err = refused("weights", "--sources", str(tmp_path / "nowhere"))
    assert "--sources" in err and "no such folder" in err
    assert "no td3 source T1" in refused("weights", "--sources", str(tmp_path))


def test_bad_numbers_and_outputs_are_one_line_before_any_work(tmp_path, refused):
    (tmp_path / "existing.json").write_text("{}")
    for args, message in (
        (("weights", "--temperature", "nan"), "argument --temperature: expected a finite number > 0"),
        (("compare", "--seeds", "-1"), "argument --seeds: expected a non-negative integer"),
        (("sources", "--timesteps", "0"), "argument --timesteps: expected a positive integer"),
        (("weights", "--json", str(tmp_path / "existing.json")), "already exists; pass --force"),
        (("calibrate", "--json", str(tmp_path / "existing.json")), "already exists; pass --force"),
        (("sk", "--json", str(tmp_path / "existing.json")), "already exists; pass --force"),
        (("sk", "--episodes", "0"), "argument --episodes: expected a positive integer"),
        (("sources", "--algorithm", "td3", "--recipe", "zoo-early"), "recipe 'zoo-early' has no td3 settings"),
        (("sources", "--gamma", "1"), "argument --gamma: expected a number in [0, 1), got '1'"),
        (("report", "--out", str(tmp_path / "none")), "no such folder"),
    ):
        err = refused(*args)
        assert message in err, (args, err)
    assert (tmp_path / "existing.json").read_text() == "{}"


def test_the_command_line_parses_without_torch_sb3_or_carol():
    """--help and every parse-time refusal stay fast: the parser needs only experiments.lunarlander.settings."""
    code = (
        "import sys; from experiments.lunarlander.commands import build_parser; "
        "build_parser().parse_args(['compare', '--targets', 'f', '-7.5,4']); "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('torch', 'stable_baselines3', 'carol')]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO_DIR)


def test_the_settings_reduction_names_are_carols():
    from carol.similarity import REDUCTIONS
    from experiments.lunarlander import settings

    assert settings.REDUCTIONS == REDUCTIONS and settings.REDUCTION in REDUCTIONS


def test_a_recipes_discount_is_replaced_only_when_asked():
    from experiments.lunarlander import sources

    zoo = sources.recipe_settings("zoo", "td3")
    assert zoo.gamma == sources.ZOO_RECIPES["td3"]["gamma"] == 0.98
    changed = sources.recipe_settings("zoo", "td3", gamma=0.99)
    assert changed == dataclasses.replace(zoo, gamma=0.99)  # nothing else changes
    assert sources.recipe_settings("paper", "dqn", timesteps=10, gamma=0.9).gamma == 0.9


def test_bad_budget_is_refused(tmp_path, refused):
    assert "--eval-every" in refused("compare", "--timesteps", "100", "--eval-every", "500", "--out", str(tmp_path))
    assert "--targets" in refused("compare", "--targets", "z")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> Path:
    """The folder of one `all --quick` run (tiny sources under OUT/sources), shared by the tests below."""
    out = tmp_path_factory.mktemp("quick") / "ll"
    result = cli("all", "--quick", "--out", str(out), "--jobs", "1")  # one process: no workers to start
    assert result.returncode == 0, result.stderr[-2000:]
    return out


@pytest.mark.slow  # builds the quick reproduction (make lunarlander-quick runs it too)
def test_quick_reproduction_runs_end_to_end_and_refuses_to_retrain_over_sources(quick_run, refused):
    out = quick_run
    for algorithm in ("td3", "dqn"):
        summary = json.loads((out / f"summary_{algorithm}.json").read_text())
        assert set(summary) == ({"a", "i"} if algorithm == "td3" else {"i"})
        for target in summary.values():
            assert set(target["methods"]) == {"CARoL", "CARoL+", "PD", "LfS", "MAML"}
        meta = json.loads((out / "meta" / algorithm / "seed0.json").read_text())
        assert meta["env_steps"] == 2 * 600 and len(meta["tasks_drawn"]) == 2  # --quick: 2 iterations of 600
        run = json.loads((out / "results" / algorithm / "i" / "MAML" / "seed0.json").read_text())
        assert run["meta_training"]["env_steps"] == meta["env_steps"]
        initial = run["curve"][0][1]  # step 0: the meta-initialisation, not LfS's random start
        lfs = json.loads((out / "results" / algorithm / "i" / "LfS" / "seed0.json").read_text())
        assert initial != lfs["curve"][0][1]
        distilled = json.loads((out / "results" / algorithm / "i" / "PD" / "seed0.json").read_text())
        assert set(distilled["sources"]) == {"T1", "T2", "T3", "T4"} and lfs["sources"] is None  # sha256 records
        assert (out / f"curves_{algorithm}.png").stat().st_size > 10_000
        weights = json.loads((out / f"weights_{algorithm}.json").read_text())["table"]
        for row in weights.values():
            assert sum(row["weights"]) == pytest.approx(1.0)
    card = json.loads((out / "sources" / "td3" / "T1" / "model_card.json").read_text())
    assert card["settings"]["timesteps"] == 1000 and "versions" in card and "git_commit" in card
    assert "--force" in refused("sources", "--tasks", "T1", "--timesteps", "100", "--out", str(out / "sources"))


@pytest.mark.slow  # builds the quick reproduction (make lunarlander-quick runs it too)
def test_a_compare_of_fewer_targets_keeps_the_weights_and_sk_of_every_target_of_the_study(
    quick_run, tmp_path, monkeypatch
):
    """The report reads sk_ALG.json and weights_ALG.json for every target of the folder, so a call with fewer
    --targets recomputes them for all of them: those with runs (`--targets j` keeps f and i) and those an
    earlier call described before any of their runs finished (`--targets f` keeps j). It does so holding the
    folder's lock, so that concurrent calls (one per target) take turns instead of writing files read before the
    other added its targets. An unreadable weights file is refused
    with a one-line error."""
    import shutil

    from experiments.lunarlander import commands, comparison, context
    from experiments.lunarlander.settings import AdaptSettings
    from runkit.errors import UsageError
    from runkit.locking import exclusive_lock

    out = tmp_path  # a copy of the quick run's td3 runs: the shared folder keeps its own files
    shutil.copytree(quick_run / "results" / "td3", out / "results" / "td3")
    asked = {}

    def assert_locked() -> None:
        with pytest.raises(BlockingIOError), exclusive_lock(comparison.study_lock(out, "td3"), blocking=False):
            pass  # another compare on this folder would wait here

    def weights_table(sources, algorithm, steps, targets):
        assert_locked()  # from the read of the folder's targets ...
        asked["weights"] = list(targets)
        return {t: {"weights": [0.25] * 4} for t in targets}

    def source_knowledge(sources_root, algorithm, targets, episodes):
        assert_locked()  # ... until the SK file is written
        asked["sk"] = list(targets)
        assert set(json.loads((out / "weights_td3.json").read_text())["table"]) == set(targets)
        return {t: {} for t in targets}

    def write_report(out, algorithm):
        assert_locked()  # the report too: the last of concurrent calls reads every finished run
        return {}

    monkeypatch.setattr(context, "weights_table", weights_table)
    monkeypatch.setattr(context, "format_weights_table", lambda table: "")
    monkeypatch.setattr(comparison, "source_knowledge", source_knowledge)
    monkeypatch.setattr(comparison, "found_run", lambda *args: None)
    monkeypatch.setattr(commands, "run_shared_tasks", lambda *args: [])
    monkeypatch.setattr(commands, "write_report", write_report)

    def compare() -> None:
        commands.compare(
            "td3", ["i"], ["LfS"], [0], AdaptSettings(), quick_run / "sources", out, 1, 2, 300, "local", None
        )
        with exclusive_lock(comparison.study_lock(out, "td3"), blocking=False):
            pass  # released on return

    compare()
    assert asked == {"weights": ["a", "i"], "sk": ["a", "i"]}  # the quick run's td3 targets
    assert set(json.loads((out / "sk_td3.json").read_text())) == {"a", "i"}
    assert set(json.loads((out / "weights_td3.json").read_text())["table"]) == {"a", "i"}

    (out / "weights_td3.json").write_text(json.dumps({"table": {"a": {}, "i": {}, "j": {}}}))  # j: no runs yet
    compare()
    assert asked == {"weights": ["a", "i", "j"], "sk": ["a", "i", "j"]}
    assert set(json.loads((out / "weights_td3.json").read_text())["table"]) == {"a", "i", "j"}

    (out / "weights_td3.json").write_text("{not json")
    with pytest.raises(UsageError, match="cannot read the study's weights file"):
        compare()


@pytest.mark.slow  # builds the quick reproduction (make lunarlander-quick runs it too)
def test_sk_matrix_calibration_and_weights_over_context_seeds_run_on_trained_sources(quick_run, lunarlander):
    out = quick_run
    common = ("--sources", str(out / "sources"), "--algorithm", "dqn")
    code, _, err = lunarlander("sk", *common, "--targets", "a", "i", "--episodes", "2", "--json", str(out / "sk.json"))
    assert code == 0, err[-2000:]
    sk = json.loads((out / "sk.json").read_text())
    assert set(sk["matrix"]) == set(SOURCE_TASKS) and all(set(row) == {"a", "i"} for row in sk["matrix"].values())
    assert set(sk["own_source_best"]) == {"a"} and sk["episodes"] == 2 and sk["reset_seeds"] == "40000..40001"
    assert set(sk["diagonal_margins"]) == {"a"} and set(sk["diagonal_margins"]["a"]["minus"]) == {"T2", "T3", "T4"}
    # --seed moves every cell's episodes; the same seed repeats the same returns
    code, _, err = lunarlander(
        "sk", *common, "--targets", "a", "--episodes", "2", "--seed", "40000", "--json", str(out / "sk_again.json")
    )
    assert code == 0, err[-2000:]
    again = json.loads((out / "sk_again.json").read_text())
    assert all(again["matrix"][s]["a"] == sk["matrix"][s]["a"] for s in SOURCE_TASKS)
    code, _, err = lunarlander(
        "sk", *common, "--targets", "a", "--episodes", "2", "--seed", "300000", "--json", str(out / "sk_moved.json")
    )
    assert code == 0, err[-2000:]
    moved = json.loads((out / "sk_moved.json").read_text())
    assert moved["reset_seeds"] == "300000..300001"
    assert any(moved["matrix"][s]["a"] != sk["matrix"][s]["a"] for s in SOURCE_TASKS)  # other episodes
    code, _, err = lunarlander(
        "calibrate", *common, "--context-seeds", "2", "--context-steps", "300", "--json", str(out / "t.json")
    )
    assert code == 0, err[-2000:]
    calibration = json.loads((out / "t.json").read_text())
    from experiments.lunarlander import weights_study

    assert calibration["chosen_temperature"] in (*weights_study.TEMPERATURE_GRID, None)  # tiny sources
    assert weights_study.choose_temperature(calibration["errors"]) == calibration["chosen_temperature"]
    code, stdout, err = lunarlander(
        "weights",
        *common,
        "--targets",
        "a",
        "b",
        "c",
        "d",
        "--context-seeds",
        "3",
        "--context-steps",
        "300",
        "--json",
        str(out / "w.json"),
    )
    assert code == 0, err[-2000:]
    assert "eq. 3 as written" in stdout
    weights = json.loads((out / "w.json").read_text())
    assert weights["context_seeds"] == [0, 1, 2] and all(len(r["errors"]) == 3 for r in weights["errors"].values())
    for row in weights["summary"].values():
        assert sum(w["mean"] for w in row["weights"].values()) == pytest.approx(1.0)


def test_resume_refuses_runs_made_with_other_settings_weights_or_sources(tmp_path):
    from experiments.lunarlander.comparison import RunSpec, found_run
    from experiments.lunarlander.settings import AdaptSettings
    from runkit.errors import UsageError

    spec, context = RunSpec("td3", "f", "CARoL", 0), [0.1, 0.0, 0.9, 0.0]
    digests = {"T1": {"model.zip": "aa"}, "T2": {"model.zip": "bb"}}
    retrained = {"T1": {"model.zip": "cc"}, "T2": {"model.zip": "bb"}}
    assert found_run(spec, AdaptSettings(), tmp_path, context, digests) is None  # nothing there yet
    spec.path(tmp_path).parent.mkdir(parents=True)
    record = {"settings": dataclasses.asdict(AdaptSettings()), "weights": context, "sources": digests}
    spec.path(tmp_path).write_text(json.dumps(record))
    assert found_run(spec, AdaptSettings(), tmp_path, context, digests) == record  # same everything: resumable
    with pytest.raises(UsageError, match="other settings"):
        found_run(spec, AdaptSettings(timesteps=123), tmp_path, context, digests)
    with pytest.raises(UsageError, match="other context weights"):  # e.g. refit models or another temperature
        found_run(spec, AdaptSettings(), tmp_path, [0.0, 0.0, 1.0, 0.0], digests)
    with pytest.raises(UsageError, match="other sources"):  # a retrained policy leaves the weights as they were
        found_run(spec, AdaptSettings(), tmp_path, context, retrained)
    pd = RunSpec("td3", "f", "PD", 0)  # uniform weights whatever the context: only the record of sources tells
    pd.path(tmp_path).parent.mkdir(parents=True)
    pd.path(tmp_path).write_text(json.dumps({"settings": dataclasses.asdict(AdaptSettings()),
                                             "weights": [0.25] * 4, "sources": digests}))  # fmt: skip
    with pytest.raises(UsageError, match="other sources"):
        found_run(pd, AdaptSettings(), tmp_path, context, retrained)
    lfs = RunSpec("td3", "f", "LfS", 0)  # no weights, no sources: any context and any sources resume it
    lfs.path(tmp_path).parent.mkdir(parents=True)
    lfs.path(tmp_path).write_text(json.dumps({"settings": dataclasses.asdict(AdaptSettings()), "weights": None,
                                              "sources": None}))  # fmt: skip
    assert found_run(lfs, AdaptSettings(), tmp_path, [0.0, 0.0, 1.0, 0.0], retrained)["weights"] is None


def test_free_flight_comes_from_box2d_contacts_not_the_leg_flags():
    from experiments.lunarlander.env import make_lunar_lander
    from experiments.lunarlander.transitions import collect_airborne

    env = make_lunar_lander(-11.0, 9.0, continuous=True)
    lander = env.unwrapped
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    kept = 0
    for steps in range(1, 20_001):  # noqa: B007 (steps is read after the loop): collect_airborne(seed=0)'s steps
        next_obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        free = not terminated and lander.last_step_in_free_flight
        kept += free
        if not free and not terminated and not (obs[6:8].any() or next_obs[6:8].any()):
            break  # the leg flags call this step airborne, yet the lander touches the moon
        obs = env.reset()[0] if (terminated or truncated) else next_obs
    else:
        pytest.fail("no step where the leg flags miss a ground contact in 20,000 random steps")
    # gymnasium clears a leg's flag on any EndContact while another contact of that leg persists (the first
    # such step here comes after about 1,300 random steps); collect_airborne leaves that step out
    data = collect_airborne(make_lunar_lander(-11.0, 9.0, continuous=True), steps, seed=0)
    assert len(data) == kept
    assert not data.obs[:, 6:8].any() and not data.next_obs[:, 6:8].any()


def test_context_keeps_only_free_flight_and_is_deterministic():
    from experiments.lunarlander.env import make_lunar_lander
    from experiments.lunarlander.transitions import collect_airborne

    data = collect_airborne(make_lunar_lander(-10.0, 5.0, continuous=False), 400, seed=1)
    assert 0 < len(data) < 400  # random actions crash the lander within 400 steps: those steps are dropped
    assert not data.obs[:, 6:8].any() and not data.next_obs[:, 6:8].any()
    again = collect_airborne(make_lunar_lander(-10.0, 5.0, continuous=False), 400, seed=1)
    np.testing.assert_array_equal(data.next_obs, again.next_obs)
    # in free flight with the engines off, the velocity changes by gravity (down) and wind (+x), nearly constant
    coast = data.actions == 0
    dvx, dvy = (data.next_obs - data.obs)[coast][:, 2:4].T
    assert dvx.mean() > 0 and dvy.mean() < 0
    assert dvy.std() < 0.05 * abs(dvy.mean())


class Stop(Exception):
    """Raised by `stop_at` to interrupt a source run, as a kill would."""


def stop_at(steps: int):
    """A callback `_on_step` that stops training at env step ``steps``."""

    def on_step(self):
        if self.num_timesteps == steps:
            raise Stop
        return True

    return on_step


@pytest.mark.parametrize("algorithm", ["dqn", "td3"])
def test_a_stopped_source_run_continues_from_its_checkpoint_and_removes_it_when_done(algorithm, tmp_path, monkeypatch):
    from experiments.lunarlander import checkpoints, sources

    settings = sources.recipe_settings("zoo", algorithm, timesteps=600, paper_net=True)
    settings = dataclasses.replace(settings, checkpoint_every=200, learning_starts=100, buffer_size=1000,
                                   transition_steps=300, transition_epochs=1, eval_episodes=1, curve_every=140,
                                   curve_episodes=1)  # fmt: skip
    assert settings.net == sources.SOURCE_NET and settings.optimizer == "adam"
    task, out = SOURCE_TASKS["T1"], tmp_path / "T1"

    with monkeypatch.context() as patch:
        patch.setattr(sources._ProgressLog, "_on_step", stop_at(450))
        with pytest.raises(Stop):
            sources.train_source("T1", task, settings, out)
    state = checkpoints.read_state(checkpoints.checkpoint_folder(out))
    assert state["steps"] == 400 and sorted(p.name for p in checkpoints.checkpoint_folder(out).iterdir()) == [
        "buffer-400.pkl",
        "learning_curve.jsonl",
        "model-400.zip",
        "state.json",
    ]  # the pair of 200 steps was removed
    longer = dataclasses.replace(settings, timesteps=10**6, eval_episodes=7, curve_every=0, transition_steps=5)
    assert checkpoints.same_settings(state, longer)  # length and evaluation-only settings may change on resume
    curve_file = checkpoints.checkpoint_folder(out) / sources.CURVE_FILE
    assert [p["steps"] for p in sources.read_curve(curve_file)] == [140, 280, 420]  # 420: after the checkpoint
    with pytest.raises(ValueError, match="other settings"):
        sources.train_source("T1", task, dataclasses.replace(settings, learning_rate=1e-2), out)

    card = sources.train_source("T1", task, settings, out)
    assert card["resumed_from_steps"] == 400 and card["network"]["hidden"] == list(sources.SOURCE_NET)
    assert [p["steps"] for p in card["learning_curve"]] == [140, 280, 420, 560]  # 420 measured again, once
    assert card["learning_curve"][0]["episodes"] == 1
    model = sources.DQN.load(out / "model.zip") if algorithm == "dqn" else sources.TD3.load(out / "model.zip")
    assert model.num_timesteps >= 600  # SB3 finishes the rollout that passes it (16 steps, or an episode)
    assert not checkpoints.checkpoint_folder(out).exists()


def test_keep_best_ships_the_learning_curves_best_point_and_survives_a_resume(tmp_path, monkeypatch):
    from experiments.lunarlander import checkpoints, sources

    settings = sources.recipe_settings("zoo", "dqn", timesteps=800, paper_net=True)
    settings = dataclasses.replace(settings, checkpoint_every=200, learning_starts=100, buffer_size=1000,
                                   transition_steps=300, transition_epochs=1, eval_episodes=1, curve_every=200,
                                   curve_episodes=1, keep_best=True)  # fmt: skip
    curve_returns = {200: 100.0, 400: 300.0, 600: 50.0, 800: 250.0}  # the best point: 400 steps

    def fake_returns(model, task, algorithm, episodes, seed, episode_steps=1000):
        return [curve_returns.get(int(model.num_timesteps), 0.0)] * episodes

    monkeypatch.setattr(sources, "evaluate_returns", fake_returns)
    out = tmp_path / "T1"
    with monkeypatch.context() as patch:
        patch.setattr(sources._ProgressLog, "_on_step", stop_at(650))
        with pytest.raises(Stop):
            sources.train_source("T1", SOURCE_TASKS["T1"], settings, out)
    assert sorted(sources.best_models(checkpoints.checkpoint_folder(out))) == [200, 400]
    card = sources.train_source("T1", SOURCE_TASKS["T1"], settings, out)  # resumes at 600
    assert [p["steps"] for p in card["learning_curve"]] == [200, 400, 600, 800]
    assert card["final_steps"] >= 800 and card["shipped_steps"] == 400
    assert sources.DQN.load(out / "model.zip").num_timesteps == 400


def test_meta_training_of_a_seed_holds_its_lock_and_a_later_call_finds_it(tmp_path, monkeypatch):
    """Compare calls on one folder with other targets share a seed's MAML initialisation: it is trained under a
    lock on its file, so a concurrent call waits and then finds it instead of training it again."""
    import torch

    import carol
    from carol.meta_learning import MetaTraining
    from experiments.lunarlander import comparison
    from experiments.lunarlander.settings import AdaptSettings
    from runkit.errors import UsageError
    from runkit.locking import exclusive_lock

    path = comparison.meta_path(tmp_path, "dqn", 3)
    trained = []

    def reptile(make_learner, tasks, iterations, inner_timesteps, meta_step, seed):
        with pytest.raises(BlockingIOError), exclusive_lock(path.parent / ".seed3.pt.lock", blocking=False):
            pass
        trained.append(seed)
        return MetaTraining(state={"w": torch.zeros(2)}, tasks=(0, 3), env_steps=20, wall_seconds=0.5)

    monkeypatch.setattr(carol, "reptile", reptile)
    job = ("dqn", 3, AdaptSettings(), tmp_path)
    card = comparison.meta_train(job)
    assert trained == [3] and card["tasks_drawn"] == ["T1", "T4"] and card["env_steps"] == 20
    assert comparison.meta_train(job) == card and trained == [3]  # found, not trained again
    with exclusive_lock(comparison.meta_path(tmp_path, "dqn", 4).parent / ".seed4.pt.lock"):  # another call's
        assert comparison.meta_train(("dqn", 4, AdaptSettings(), tmp_path), wait=False) is None
    assert trained == [3]
    assert torch.load(path, weights_only=True)["w"].shape == (2,)
    with pytest.raises(UsageError, match="was made with other settings"):  # compare checks this before writing
        comparison.found_meta_training(tmp_path, "dqn", 3, AdaptSettings(maml_iterations=7))


def test_a_run_another_call_holds_is_passed_then_found_and_a_free_one_is_run_once(tmp_path, monkeypatch):
    """Concurrent compare calls on one folder may be given the same run: a call that finds it claimed passes it
    (run_one returns None, writes nothing), and finds the holder's file once it is written; a file the other
    call made with other settings is refused. A free run is computed holding its claim."""
    from dataclasses import asdict

    from experiments.lunarlander import comparison
    from experiments.lunarlander.settings import AdaptSettings
    from runkit.errors import UsageError
    from runkit.locking import claim, exclusive_lock, lock_file_for
    from runkit.runs import write_json

    spec = comparison.RunSpec("td3", "-7.5,5", "LfS", 2)
    path = spec.path(tmp_path)
    job = (spec, AdaptSettings(), tmp_path / "sources", tmp_path, [0.25] * 4, {})
    other_call = {"settings": asdict(AdaptSettings()), "weights": None, "sources": None, "by": "the other call"}
    adapted = []

    def adapt(spec, *args):
        with claim(lock_file_for(path), wait=False) as held:
            assert not held  # run_one holds the run's claim while it computes it
        adapted.append(spec)
        return {**other_call, "by": "this call", "final": {"mean": 1.0}, "seconds": 0.1}

    monkeypatch.setattr(comparison, "adapt", adapt)
    with exclusive_lock(lock_file_for(path)):  # another call is running it
        assert comparison.run_one(job, wait=False) is None and not path.exists()
        write_json(path, other_call)
        assert comparison.run_one(job, wait=False) == other_call
        write_json(path, {**other_call, "settings": asdict(AdaptSettings(timesteps=1000))})
        with pytest.raises(UsageError, match="was made with other settings"):
            comparison.run_one(job, wait=False)
    path.unlink()
    record = comparison.run_one(job, wait=False)
    assert adapted == [spec] and json.loads(path.read_text()) == record
    assert comparison.run_one(job) == record and adapted == [spec]  # found, not run again


@pytest.mark.slow  # builds the quick reproduction (make lunarlander-quick runs it too)
def test_two_compare_processes_given_the_same_runs_compute_each_once(quick_run, tmp_path):
    """Two real compare processes with one command on one folder: every run is computed by one of them only,
    and both end with every run's file in place."""
    import re

    out = tmp_path / "study"
    args = ["compare", "--algorithm", "td3", "--targets", "i", "--seeds", "0", "1", "--methods", "LfS", "CARoL",
            "--timesteps", "600", "--eval-every", "300", "--eval-episodes", "2", "--final-eval-episodes", "2",
            "--learning-starts", "100", "--sk-episodes", "1", "--jobs", "1", "--sources", str(quick_run / "sources"),
            "--out", str(out)]  # fmt: skip
    calls = [subprocess.Popen([sys.executable, "-m", "experiments.lunarlander", *args], cwd=REPO_DIR, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]  # fmt: skip
    outputs = [call.communicate(timeout=600) for call in calls]
    assert [call.returncode for call in calls] == [0, 0], [err[-2000:] for _, err in outputs]
    computed = [run for stdout, _ in outputs for run in re.findall(r"^\[td3 i (\S+) seed (\d)\] final", stdout, re.M)]
    assert sorted(computed) == [("CARoL", "0"), ("CARoL", "1"), ("LfS", "0"), ("LfS", "1")]
    assert sorted(str(p.relative_to(out)) for p in out.glob("results/td3/i/*/seed*.json")) == [
        f"results/td3/i/{m}/seed{s}.json" for m in ("CARoL", "LfS") for s in (0, 1)
    ]


@pytest.mark.slow  # builds the quick reproduction (make lunarlander-quick runs it too)
def test_a_compare_refused_for_a_run_made_otherwise_rewrites_nothing(quick_run, tmp_path, lunarlander):
    """A finished run made with other settings is refused (exit 2, one line) before the study's weights and SK
    files are rewritten."""
    import hashlib
    import shutil

    out = tmp_path / "study"
    shutil.copytree(quick_run, out, ignore=shutil.ignore_patterns("sources"))

    def digests() -> dict[Path, str]:
        return {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in out.rglob("*") if p.is_file()}

    before = digests()
    code, _, err = lunarlander(
        "compare",
        "--algorithm",
        "td3",
        "--targets",
        "a",
        "--seeds",
        "0",
        "--methods",
        "LfS",
        "--timesteps",
        "900",
        "--eval-every",
        "300",
        "--eval-episodes",
        "2",
        "--final-eval-episodes",
        "3",
        "--learning-starts",
        "300",
        "--context-steps",
        "300",
        "--sources",
        str(quick_run / "sources"),
        "--out",
        str(out),
    )
    assert code == 2 and "was made with other settings" in err and len(err.strip().splitlines()) == 1, err
    assert digests() == before  # the lock files were there already: the quick run made them
