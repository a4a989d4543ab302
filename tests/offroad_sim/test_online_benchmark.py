"""The changing-ground benchmark (offroad_sim.online): latency, one tiny run of every method, resuming."""

import json

import pytest

from offroad_sim import seeds
from offroad_sim.online.__main__ import main
from offroad_sim.online.latency import crossing_latencies, median_latency
from offroad_sim.online.protocol import ETA_EVAL, METHODS, TARGETS, unit_path


def test_latency_counts_steps_until_the_weight_is_on_the_new_side():
    friction = [0.9, 0.9, 0.4, 0.4, 0.4, 0.4, 0.9, 0.9, 0.4]
    weight = [0.5, 0.9, 0.9, 0.8, 0.3, 0.2, 0.2, 0.7, 0.9]
    latencies, censored = crossing_latencies(friction, weight)
    assert latencies == [2, 1] and censored == 1  # the last change ends the episode on the old side
    assert median_latency(latencies) == 1.5 and median_latency([]) is None
    assert crossing_latencies([0.4] * 5, [0.9] * 5) == ([], 0)
    with pytest.raises(ValueError):
        crossing_latencies([0.4, 0.9], [0.5])


def test_the_benchmark_phases_use_their_own_reset_seeds():
    span = seeds.PIPELINE_STRIDE * 100  # 100 run seeds of a full phase each
    ours = {"QUALITY_TRIALS": seeds.QUALITY_TRIALS, "ETA_EVAL": ETA_EVAL}
    others = {k: v for k, v in vars(seeds).items() if k.isupper() and k != "PIPELINE_STRIDE"} | ours
    for name, mine in ours.items():
        assert all(s + span <= mine or mine + span <= s for k, s in others.items() if k != name)


TINY = ["--episodes", "2", "--context-trials", "2", "--iterations", "1", "--episodes-per-iteration", "1",
        "--quality-episodes", "1", "--trace-episodes", "1"]  # fmt: skip


@pytest.mark.slow
def test_a_tiny_run_of_every_method_writes_units_and_a_summary(tmp_path, capsys):
    targets = ["ridge-patches", "rock"]
    main(["run", "--out", str(tmp_path), "--targets", *targets, "--seeds", "0", "--eta", "4", *TINY])
    units = [(t, m, 0) for t in targets for m in METHODS]
    assert all(unit_path(tmp_path, u).is_file() for u in units)
    summary = json.loads((tmp_path / "summary.json").read_text())
    rows = summary["rows"]
    assert {(r["target"], r["method"]) for r in rows} == {(t, m) for t, m, _ in units}
    for r in rows:
        assert r["episodes"] == 2 and 0 <= r["successes"] <= 2 and r["changing"] == TARGETS[r["target"]]
        assert (r["latency_steps_median"] is not None) <= (r["method"] == "CARoL online")
    online = json.loads(unit_path(tmp_path, ("ridge-patches", "CARoL online", 0)).read_text())
    trace = online["traces"][0]
    assert len(trace["weight"]) == len(trace["friction"]) == online["results"][0]["steps"] + 1
    assert all(0.0 <= w <= 1.0 for w in trace["weight"])
    for target in targets:  # paired: every method drives the same reset seeds
        reset_seeds = {tuple(r["seed"] for r in json.loads(unit_path(tmp_path, (target, m, 0)).read_text())["results"])
                       for m in METHODS}  # fmt: skip
        assert len(reset_seeds) == 1
    capsys.readouterr()
    main(["run", "--out", str(tmp_path), "--targets", *targets, "--seeds", "0", "--eta", "4", *TINY])
    assert "0 units computed" in capsys.readouterr().out
    plot = tmp_path / "trace.png"
    main(["summary", "--out", str(tmp_path), "--plot", str(plot)])
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_a_folder_refuses_other_settings_and_quality_needs_eta(tmp_path, capsys):
    main(["run", "--out", str(tmp_path), "--targets", "rock", "--methods", "SK grass", "--seeds", "0", *TINY])
    capsys.readouterr()
    with pytest.raises(SystemExit) as err:
        main(["run", "--out", str(tmp_path), "--targets", "rock", "--methods", "SK grass", "--seeds", "1",
              *TINY[:-2], "--trace-episodes", "2"])  # fmt: skip
    assert err.value.code == 2 and "other settings" in capsys.readouterr().err
    with pytest.raises(SystemExit) as err:
        main(["run", "--out", str(tmp_path), "--targets", "rock", "--methods", "CARoL quality", "--seeds", "0", *TINY])
    assert err.value.code == 2 and "eta" in capsys.readouterr().err


def test_the_online_error_scale_is_the_sources_own_change_variance():
    import numpy as np

    from carol.online import source_change_variance
    from offroad_sim.online.runner import benchmark_sources

    models = [s.transition_model for s in benchmark_sources()]
    expected = (models[0].out_std.double().numpy() ** 2 + models[1].out_std.double().numpy() ** 2) / 2
    np.testing.assert_allclose(source_change_variance(models), expected)
    assert source_change_variance(models).shape == (len(models[0].target_dims),)
    with pytest.raises(ValueError):
        source_change_variance([])


def test_evaluate_drives_carol_online_and_refuses_a_bad_source_list(capsys):
    from offroad_sim.cli.evaluate import main as evaluate

    evaluate(["--policy", "online:policies/concrete,policies/grass", "--terrain", "ridge-patches", "--episodes", "1",
              "--json", "--no-progress"])  # fmt: skip
    data = json.loads(capsys.readouterr().out)
    assert data["episodes"] == 1 and data["policy"].startswith("online:")
    for bad in ("online:", "online:policies/nope"):
        with pytest.raises(SystemExit) as err:
            evaluate(["--policy", bad, "--terrain", "rock"])
        assert err.value.code == 2 and "--policy" in capsys.readouterr().err


def test_a_summary_of_a_folder_without_units_is_refused_and_keeps_the_old_one(tmp_path, refusal):
    (tmp_path / "summary.json").write_text('{"rows": [1]}')
    assert "no finished units" in refusal(main, ["summary", "--out", str(tmp_path)])
    assert (tmp_path / "summary.json").read_text() == '{"rows": [1]}'


def test_claims_pair_the_seeds_less_the_margin_and_angles_win_when_lower():
    from offroad_sim.online.summary import claim_rows

    def row(method, seed, successes, roll):
        return {"target": "rock", "method": method, "pipeline_seed": seed, "episodes": 10, "successes": successes,
                "roll_mean_deg": roll, "pitch_mean_deg": 5.0}  # fmt: skip

    rows = [row("CARoL", s, 5, 9.0 + s) for s in range(4)] + [row("CARoL online", s, 6 + s % 2, 7.0 + s)
                                                              for s in range(4)]  # fmt: skip
    claims = {(c["method"], c["baseline"], c["metric"], c["target"]): c for c in claim_rows(rows)}
    online = claims[("CARoL online", "CARoL", "success", "rock")]  # +0.1 or +0.2 per seed, margin -0.02
    assert online["margin"] == -0.02 and online["interval"]["mean"] == pytest.approx(0.17)
    assert online["verdict"] == "supported" and online["interval"]["n"] == 4
    roll = claims[("CARoL online", "CARoL", "roll_mean_deg", "rock")]  # 2 degrees lower on every seed
    assert roll["interval"]["mean"] == pytest.approx(-2.0) and roll["verdict"] == "supported"
    pitch = claims[("CARoL online", "CARoL", "pitch_mean_deg", "rock")]
    assert pitch["interval"]["mean"] == 0.0 and pitch["verdict"] == "undecided"
    assert claims[("CARoL quality", "CARoL", "success", "rock")]["interval"] is None  # no rows: no interval


@pytest.mark.parametrize(
    "flag, value", [("--context-trials", 2001), ("--episodes", 1001), ("--quality-episodes", 1001)]
)
def test_a_phase_longer_than_its_reset_seeds_is_refused_before_any_work(flag, value, tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main(["run", "--out", str(tmp_path / "b"), flag, str(value)])
    assert err.value.code == 2 and f"{flag} {value}: at most" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()
