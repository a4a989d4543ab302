"""The benchmark protocol end to end on a tiny budget: units, resume without recomputing, the report's numbers."""

import dataclasses
import json

import pytest

from offroad_sim.adaptation import protocol
from offroad_sim.adaptation.benchmark import SOURCES_RECORD
from offroad_sim.cli import benchmark


@pytest.fixture(scope="module")
def carded_sources(tmp_path_factory):
    """Two untrained PPO policies with transition models fitted on a few context episodes (the real input and
    target dims) and model cards giving their frictions (for friction-linear weights)."""
    from stable_baselines3 import PPO

    from carol import Source, fit_transition_model, save_source
    from offroad_sim.env import OffroadNavEnv
    from offroad_sim.sources.context_data import (
        CONTEXT_INPUT_DIMS,
        CONTEXT_TARGET_DIMS,
        collect_episodes,
        context_explorer,
    )

    root = tmp_path_factory.mktemp("carded")
    folders = []
    for name, friction, seed in (("concrete", 0.9, 1), ("grass", 0.4, 2)):
        env = OffroadNavEnv(terrain=name)
        model = PPO("MlpPolicy", env, seed=seed, n_steps=64, device="cpu")
        data, _ = collect_episodes(env, context_explorer(seed), [0], progress=False)
        transition, _ = fit_transition_model(data.obs, data.actions, data.next_obs, input_dims=CONTEXT_INPUT_DIMS,
                                             target_dims=CONTEXT_TARGET_DIMS, epochs=2, seed=seed)  # fmt: skip
        folder = save_source(Source(name, model, transition), root / name)
        (folder / "model_card.json").write_text(json.dumps({"friction": friction}))
        folders.append(folder)
    return folders


def test_run_resumes_from_its_parts_and_the_report_has_every_method(carded_sources, tmp_path, monkeypatch, refusal):
    tiny = dataclasses.replace(protocol.PROTOCOL, iterations=1, episodes_per_iteration=1, eval_episodes=2,
                               lfs_multiplier=2, context_trials=1)  # fmt: skip
    target = dataclasses.replace(protocol.TARGETS["rock-0.45"], seeds=(0,))
    monkeypatch.setattr(protocol, "PROTOCOL", tiny)
    monkeypatch.setattr(protocol, "TARGETS", {target.name: target})
    sources = ["--sources", *map(str, carded_sources)]
    benchmark.main(["run", "--out", str(tmp_path), "--workers", "1", *sources])
    parts = sorted((tmp_path / target.name / "parts").rglob("*.json"))
    names = {p.stem for p in parts if p.parent.name == "seed0"}
    assert names == {"context", "SK_concrete", "SK_grass", "CARoL", "CARoLplus", "PD", "LfS", "LfS_x2",
                     "Friction-linear"}  # fmt: skip
    stamps = {p: p.stat().st_mtime_ns for p in parts}
    benchmark.main(["run", "--out", str(tmp_path), "--workers", "1", *sources])  # finished: nothing recomputed
    assert {p: p.stat().st_mtime_ns for p in parts} == stamps

    out = tmp_path / "report.json"
    benchmark.main(["report", "--out", str(tmp_path), "--json", str(out), *sources])
    report = json.loads(out.read_text())["targets"][target.name]
    assert report["seeds"] == [0] and report["episodes_per_method_and_seed"] == 2
    assert set(report["methods"]) == {"SK concrete", "SK grass", "CARoL", "CARoL+", "PD", "LfS", "LfS x2",
                                      "Friction-linear"}  # fmt: skip
    for row in report["methods"].values():
        success = row["success"]
        assert 0.0 <= success["low"] <= success["mean"] <= success["high"] <= 1.0
    assert set(report["paired_differences"]) == {f"CARoL - {m}" for m in ("SK concrete", "SK grass", "PD", "LfS",
                                                                         "LfS x2", "Friction-linear")}  # fmt: skip
    assert report["claims"]["C4"].keys() == {"auc vs LfS", "success vs PD"}
    with pytest.raises(SystemExit) as stop:  # an existing report is kept without --force
        benchmark.main(["report", "--out", str(tmp_path), "--json", str(out), *sources])
    assert stop.value.code == 2

    # Another protocol (here more context trials) never reuses these parts: run and report refuse the folder.
    monkeypatch.setattr(protocol, "PROTOCOL", dataclasses.replace(tiny, context_trials=2))
    for command in ("run", "report"):
        err = refusal(benchmark.main, [command, "--out", str(tmp_path), *sources])
        assert "was made with other settings: context_trials 1 (now 2); use another --out" in err
    assert {p: p.stat().st_mtime_ns for p in parts} == stamps


def test_friction_linear_weights_are_linear_between_the_sources_frictions():
    from offroad_sim.adaptation.methods import friction_linear_weights

    assert friction_linear_weights([0.9, 0.4], 0.65).tolist() == pytest.approx([0.5, 0.5])
    assert friction_linear_weights([0.9, 0.4], 0.45).tolist() == pytest.approx([0.1, 0.9])
    assert friction_linear_weights([0.9, 0.4], 0.9).tolist() == pytest.approx([1.0, 0.0])
    assert friction_linear_weights([0.9, 0.4], 0.2).tolist() == pytest.approx([0.0, 1.0])  # outside: the nearest source
    assert friction_linear_weights([0.25, 0.4, 0.9, 1.2], 1.0).tolist() == pytest.approx([0, 0, 2 / 3, 1 / 3])
    with pytest.raises(ValueError):
        friction_linear_weights([0.4, 0.4], 0.5)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "--workers", "0"], "--workers"),
        (["run", "--targets", "moon"], "--targets"),
        (["context", "--frictions", "nan"], "--frictions"),
        (["context", "--trials", "40", "--max-trials", "20"], "--max-trials 20 is below --trials 40"),
        (["context", "--width", "-0.1"], "--width: expected a number in [0, 1]"),
        (["premise", "--sources", "/nonexistent/source"], "/nonexistent/source"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(argv, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as stop:
        benchmark.main([*argv, "--out", str(tmp_path / "b")] if argv[0] != "premise" else argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 1 and message in err[-1] and "Traceback" not in "".join(err)
    assert not (tmp_path / "b").exists()


def test_a_folder_made_with_other_sources_is_refused_before_any_work(carded_sources, tmp_path, capsys):
    """Finished units are skipped on a rerun, so results of retrained sources must not land among stale ones."""
    out = tmp_path / "bench"
    sources = ["--sources", *map(str, carded_sources)]
    benchmark.main(["premise", "--out", str(out), "--episodes", "1", *sources])
    record = json.loads((out / SOURCES_RECORD).read_text())
    assert set(record) == {"concrete", "grass"} and all(len(d["model.zip"]) == 64 for d in record.values())
    results = sorted((out / "premise").glob("*.json"))
    stamps = [p.stat().st_mtime_ns for p in results]
    record["grass"]["model.zip"] = "0" * 64  # as if the grass source had been retrained since
    (out / SOURCES_RECORD).write_text(json.dumps(record))
    for argv in (["premise", *sources], ["report", *sources], ["run", "--workers", "1", *sources]):
        with pytest.raises(SystemExit) as stop:
            benchmark.main([argv[0], "--out", str(out), *argv[1:]])
        assert stop.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert "made with other sources (differing: grass;" in err[-1] and "Traceback" not in "".join(err)
    assert [p.stat().st_mtime_ns for p in results] == stamps

    (out / SOURCES_RECORD).write_text("{not json")
    with pytest.raises(SystemExit) as stop:
        benchmark.main(["premise", "--out", str(out), *sources])
    assert stop.value.code == 2 and "is not JSON" in capsys.readouterr().err

    (out / SOURCES_RECORD).unlink()  # results with no record of their sources: refused too
    with pytest.raises(SystemExit) as stop:
        benchmark.main(["premise", "--out", str(out), "--episodes", "1", *sources])
    assert stop.value.code == 2 and "without sources.json" in capsys.readouterr().err
