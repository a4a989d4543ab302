"""The held-out benchmark end to end on a tiny budget: units, resume without recomputing, the summary's rows;
its plan, the LfS recipe and the statistics."""

import dataclasses
import json

import pytest

from offroad_sim.adaptation import protocol
from offroad_sim.adaptation.benchmark import SOURCES_RECORD
from offroad_sim.cli import benchmark


@pytest.fixture(scope="module")
def carded_sources(tmp_path_factory):
    """Two untrained PPO policies with transition models fitted on a few context episodes (the real input and
    target dims) and model cards giving their frictions."""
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


def tiny_protocol(monkeypatch, carded_sources):
    """The protocol on a tiny budget with the carded sources as source seed 0 and the concrete one as the ceiling."""
    from offroad_sim.adaptation import heldout

    tiny = dataclasses.replace(protocol.PROTOCOL, iterations=1, episodes_per_iteration=1, eval_episodes=2,
                               lfs_multiplier=10, context_trials=2, context_max_trials=2, quality_episodes=1,
                               fixed_weights=protocol.SWEEP_WEIGHTS)  # fmt: skip
    monkeypatch.setattr(protocol, "PROTOCOL", tiny)
    pairs = tuple((f / "model.zip", f / "transition.pt") for f in carded_sources)
    monkeypatch.setattr(heldout, "SOURCE_SEEDS", {0: pairs})
    monkeypatch.setattr(heldout, "CEILING", carded_sources[0])
    heldout._sources.cache_clear()
    heldout._ceiling.cache_clear()


def test_run_computes_each_unit_once_and_the_summary_has_one_row_per_unit(carded_sources, tmp_path, monkeypatch):
    from offroad_sim.adaptation.heldout import ROW_KEYS

    tiny_protocol(monkeypatch, carded_sources)
    methods = ["CARoL", "SK concrete", "SK grass", "PD", "fixed w=0.3", "LfS", "ceiling", "CARoL quality"]
    argv = ["run", "--out", str(tmp_path), "--workers", "1", "--targets", "rock-0.60", "rock-field",
            "--source-seeds", "0", "--pipeline-seeds", "0", "--methods", *methods]  # fmt: skip
    benchmark.main(argv)
    rows = json.loads((tmp_path / "summary.json").read_text())["rows"]
    assert all(tuple(r) == ROW_KEYS for r in rows)
    units = {(r["target"], r["method"], r["pipeline_seed"], r["source_seed"]) for r in rows}
    assert units == {(t, m, 0, 0) for t in ("rock-0.60", "rock-field") for m in methods}
    by_unit = {(r["target"], r["method"], r["pipeline_seed"]): r for r in rows}
    assert by_unit[("rock-0.60", "fixed w=0.3", 0)]["weight_concrete"] == 0.3
    assert by_unit[("rock-field", "ceiling", 0)]["weight_concrete"] is None
    assert by_unit[("rock-field", "CARoL", 0)]["friction"] is None
    assert by_unit[("rock-0.60", "CARoL", 0)]["friction"] == 0.6
    context = json.loads((tmp_path / "rock-0.60" / "sources0" / "parts" / "seed0" / "context.json").read_text())
    assert by_unit[("rock-0.60", "CARoL", 0)]["weight_concrete"] == context["weights"][0]
    # CARoL quality's weight: eq. 4 tilted by the seed's quality trials at the protocol's eta.
    from carol.quality import quality_weights, source_advantages

    quality = json.loads((tmp_path / "rock-0.60" / "sources0" / "parts" / "seed0" / "quality.json").read_text())
    tilted = quality_weights(context["errors"], source_advantages(quality["successes"]), 0.1, protocol.QUALITY_ETA)
    assert by_unit[("rock-0.60", "CARoL quality", 0)]["weight_concrete"] == pytest.approx(tilted[0], abs=1e-12)
    assert [len(s) for s in quality["successes"]] == [1, 1]
    for row in rows:
        assert row["episodes"] == 2 and 0 <= row["successes"] <= 2
    # The ceiling is the same policy as SK concrete here: the same episodes, so the same numbers.
    for t in ("rock-0.60", "rock-field"):
        ceiling, sk = by_unit[(t, "ceiling", 0)], by_unit[(t, "SK concrete", 0)]
        assert (ceiling["successes"], ceiling["roll_mean_deg"]) == (sk["successes"], sk["roll_mean_deg"])

    parts = sorted(tmp_path.rglob("parts/**/*.json"))
    stamps = {p: p.stat().st_mtime_ns for p in parts}
    benchmark.main(argv)  # finished: nothing recomputed
    assert {p: p.stat().st_mtime_ns for p in parts} == stamps
    benchmark.main(["report", "--out", str(tmp_path), "--plot", str(tmp_path / "sweep.png")])
    assert (tmp_path / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(SystemExit) as stop:  # no pair of source seed 1 here
        benchmark.main(["report", "--out", str(tmp_path), "--source-seeds", "1"])
    assert stop.value.code == 2

    # The run's config: LfS has the shipped sources' PPO recipe, the target's architecture.
    from offroad_sim.constants import POLICIES_DIR

    config = json.loads((tmp_path / "rock-0.60" / "config.json").read_text())["config"]
    for name in ("concrete", "grass"):
        recipe = dict(json.loads((POLICIES_DIR / name / "model_card.json").read_text())["ppo"])
        assert config["lfs_recipe"] == {k: v for k, v in recipe.items() if k != "net_arch"}
        assert config["net_arch"] == [32, 32] != recipe["net_arch"]
    # Other settings never reuse these units: the folder is refused before any work.
    monkeypatch.setattr(protocol, "PROTOCOL", dataclasses.replace(protocol.PROTOCOL, eval_episodes=3))
    with pytest.raises(SystemExit) as stop:
        benchmark.main([*argv[: -len(methods) - 1], "--methods", "PD", "--pipeline-seeds", "2"])
    assert stop.value.code == 2 and not (tmp_path / "rock-0.60" / "sources0" / "parts" / "seed2").exists()


def test_the_plan_runs_the_decisive_units_first_and_holds_every_unit_once():
    units = protocol.plan()
    assert len(units) == len(set(units))
    first = units[: 2 * len(protocol.PIPELINE_SEEDS) * 4]
    assert {(u[0], u[1], u[3]) for u in first} == {(t, 0, m) for t in ("rock-field", "rock-0.60")
                                                    for m in ("CARoL", "SK concrete", "SK grass", "PD")}  # fmt: skip
    assert units[len(first)][3] == "CARoL quality" and units[-1][3] == "LfS x10"
    names = {u[3] for u in units}
    assert {"fixed w=0.0", "fixed w=0.3", "fixed w=1.0", "ceiling", "CARoL+", "LfS", "CARoL quality"} <= names
    assert {u[0] for u in units} == set(protocol.TARGETS) and {u[1] for u in units} == {0, 1}


def test_fixed_weights_give_the_first_source_its_weight():
    from offroad_sim.adaptation.methods import fixed_name, fixed_weights

    assert fixed_weights(0.3, 2).tolist() == pytest.approx([0.3, 0.7]) and fixed_name(0.3) == "fixed w=0.3"
    for weight, n in ((1.2, 2), (-0.1, 2), (0.5, 3)):
        with pytest.raises(ValueError):
            fixed_weights(weight, n)


def row(method, seed, successes, weight=None, target="rock-0.60"):
    return {
        "target": target,
        "friction": 0.6,
        "method": method,
        "weight_concrete": weight,
        "pipeline_seed": seed,
        "source_seed": 0,
        "episodes": 10,
        "successes": successes,
        "roll_mean_deg": 5.0,
        "pitch_mean_deg": 9.0,
    }


def test_paired_t_intervals_and_verdicts_have_known_answers():
    from scipy import stats

    from offroad_sim.adaptation.claims import paired, t_interval, verdict

    values = t_interval([0.1, 0.2, 0.3])
    half = stats.t.ppf(0.975, 2) * 0.1 / 3**0.5
    assert values["mean"] == pytest.approx(0.2) and values["high"] - values["mean"] == pytest.approx(half)
    assert t_interval([0.4]) is None
    assert paired({(0, 0): 0.5, (1, 0): 0.7, (2, 0): 0.9}, {(0, 0): 0.4, (1, 0): 0.5, (3, 0): 0.0})["n"] == 2
    assert verdict({"low": 0.01, "high": 0.05}, True) == "supported"
    assert verdict({"low": -0.05, "high": -0.01}, True) == "contradicted"
    assert verdict({"low": -0.05, "high": -0.01}, False) == "supported"
    assert verdict({"low": -0.01, "high": 0.05}, True) == "undecided" and verdict(None, True) == "undecided"


def test_the_oracle_mixture_is_chosen_on_the_other_pipeline_seeds():
    from offroad_sim.adaptation.claims import oracle_mixture

    rows = []
    for seed in range(4):  # odd seeds favour w = 1, even seeds w = 0
        rows += [row("fixed w=0.0", seed, 9 if seed % 2 == 0 else 1, 0.0),
                 row("fixed w=1.0", seed, 2 if seed % 2 == 0 else 8, 1.0)]  # fmt: skip
    values, chosen = oracle_mixture(rows, "rock-0.60")
    assert chosen == {0: 1.0, 1: 0.0}  # reported on even seeds: the best on the odd ones, and vice versa
    assert values == {(0, 0): 0.2, (2, 0): 0.2, (1, 0): 0.1, (3, 0): 0.1}


def test_the_sweep_curve_is_the_mean_and_standard_error_over_pairs_by_weight():
    from offroad_sim.adaptation.sweep_plot import sweep_curve

    rows = [row(f"fixed w={w}", seed, k, w) for w, ks in ((1.0, (4, 6)), (0.2, (3, 3))) for seed, k in enumerate(ks)]
    flat = [v for point in sweep_curve(rows, "rock-0.60") for v in point]  # (weight, mean, standard error)
    assert flat == pytest.approx([0.2, 0.3, 0.0, 1.0, 0.5, 0.1])


def test_blending_is_judged_by_the_best_inside_weight_chosen_on_the_other_pipeline_seeds():
    from offroad_sim.adaptation.claims import blend_claims

    per_seed = {0.0: (3, 3), 0.4: (7, 6), 0.6: (5, 7), 1.0: (5, 5)}  # weight -> successes on (even, odd) seeds
    rows = [row(f"fixed w={w}", seed, found[seed % 2], w) for w, found in per_seed.items() for seed in range(4)]
    table = blend_claims(rows, "rock-0.60")
    low, high = (table[f"B success: best inside weight - fixed w={end} - 0.05"] for end in (0.0, 1.0))
    assert low["inside_weights"] == {0: 0.6, 1: 0.4}  # even seeds get 0.6 (best on odd), odd seeds 0.4
    assert low["interval"]["mean"] == pytest.approx(0.20) and low["verdict"] == "supported"  # 0.5 / 0.6 vs 0.3
    assert high["interval"]["mean"] == pytest.approx(0.0) and high["verdict"] == "undecided"  # vs 0.5: +0 / +0.1
    assert blend_claims([r for r in rows if r["weight_concrete"] in (0.0, 1.0)], "rock-0.60") == {}
    assert blend_claims([r for r in rows if r["weight_concrete"] != 1.0], "rock-0.60") == {}  # one endpoint
    assert blend_claims([r for r in rows if r["pipeline_seed"] % 2 == 0], "rock-0.60") == {}  # one parity


def test_a_partly_run_sweep_compares_its_weights_on_the_pairs_every_weight_has():
    from offroad_sim.adaptation.claims import on_pairs, sweep_values

    rows = [row("fixed w=0.0", seed, 3, 0.0) for seed in range(4)] + [row("fixed w=0.5", 1, 9, 0.5)]
    assert sweep_values(rows, "rock-0.60") == {0.0: {(1, 0): 0.3}, 0.5: {(1, 0): 0.9}}
    assert sweep_values(rows, "rock-field") == {}
    rows += [row("CARoL", 1, 5, None), row("CARoL", 2, 7, 0.25)]
    assert on_pairs(rows, "rock-0.60", "CARoL", {(1, 0)}) == (0.5, None)  # a row without a weight
    assert on_pairs(rows, "rock-0.60", "CARoL", {(1, 0), (2, 0)}) == (pytest.approx(0.6), 0.25)
    assert on_pairs(rows, "rock-0.60", "CARoL", {(3, 0)}) is None


def test_the_sweep_table_reports_the_oracle_carol_on_the_same_pairs_and_whether_blending_is_required():
    from offroad_sim.adaptation.claims import both, sweep_markdown

    assert (both(["supported", "supported"]), both(["supported", "undecided"]), both([])) == (
        "supported", "undecided", "undecided")  # fmt: skip
    assert both(["undecided", "contradicted"]) == "contradicted"
    per_seed = {0.0: (3, 3), 0.4: (7, 6), 0.6: (5, 7), 1.0: (5, 5)}
    rows = [row(f"fixed w={w}", seed, found[seed % 2], w) for w, found in per_seed.items() for seed in range(4)]
    rows += [row("CARoL", seed, 4, 0.5) for seed in range(4)] + [row("CARoL", 9, 10, 1.0)]  # seed 9: not swept
    line = sweep_markdown(rows, ["rock-0.60", "rock-field"]).splitlines()[-1]  # no sweep on the field
    # oracle: w=0.6 (best on odd seeds) gives 0.5 on even seeds, 0.4 gives 0.6 on odd; CARoL 0.4 on the four pairs
    assert line.startswith("| rock-0.60 | 4 | 0.300 | 0.650 | 0.600 | 0.500 | 0.550 (0.6 / 0.4) | 0.400 (0.50) | 0.150")
    assert line.endswith("| undecided |")  # blending: +0.20 over w=0 but only +0 over w=1 (less 0.05)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "--workers", "0"], "--workers"),
        (["run", "--targets", "moon"], "--targets"),
        (["run", "--methods", "Oracle"], "--methods: unknown Oracle"),
        (["context", "--frictions", "nan"], "--frictions"),
        (["context", "--trials", "40", "--max-trials", "20"], "--max-trials 20 is below --trials 40"),
        (["context", "--width", "-0.1"], "--width: expected a number in [0, 1]"),
        (["context", "--trials", "40", "--max-trials", "2001"], "--max-trials 2001: at most 2000"),
        (["context", "--source-seed", "7"], "--source-seed"),
        (["context", "--source-seed", "0", "--sources", "policies/grass"], "--source-seed names the sources"),
        (["premise", "--sources", "/nonexistent/source"], "/nonexistent/source"),
        (["report", "--plot", "sweep.txt"], "--plot sweep.txt: expected a file name ending in .png"),
        (["report", "--source-seeds", "7"], "--source-seeds"),
        (["report", "--source-seeds", "1"], "no finished units of --source-seeds 1"),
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
    for argv in (["premise", *sources], ["context", "--seeds", "0", *sources]):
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


def test_context_bias_reads_every_rule_from_one_stream_of_the_measured_episodes(carded_sources, tmp_path, monkeypatch):
    from offroad_sim.adaptation import benchmark as library
    from offroad_sim.adaptation.config import AdaptConfig
    from offroad_sim.adaptation.context import measure_context
    from offroad_sim.sources.context_data import context_explorer
    from offroad_sim.sources.loading import load_sources

    monkeypatch.setattr(library, "BIAS_TARGETS", ((0.6, "rock-0.60"),))
    monkeypatch.setattr(library, "BIAS_RULES", {"fixed 2": (2, 2, 1.0), "sequential 2-4": (2, 4, 0.0)})
    monkeypatch.setattr(library, "BIAS_REFERENCE", (4, 4, 1.0))
    pairs = [(f / "model.zip", f / "transition.pt") for f in carded_sources]
    table = library.context_bias(tmp_path, pairs, seeds=[3])
    unit = json.loads((tmp_path / "context-bias" / "rock-0.60-seed3.json").read_text())["weights"]
    cfg, sources = AdaptConfig(), load_sources(pairs)
    for rule, (trials, cap, width) in (("fixed 2", (2, 2, 1.0)), ("sequential 2-4", (2, 4, 0.0))):
        alone = measure_context(sources, "rock", 0.6, context_explorer(3, cfg.explorer_noise), trials, 3,
                                max_trials=cap, width=width, progress=False)  # fmt: skip
        assert unit[rule]["weights"] == pytest.approx(alone.weights.tolist())
    assert unit["sequential 2-4"]["trials"] == 4  # width 0 is never reached: the cap
    assert "| rock-0.60 | reference |" in table and "+0.000 | 0.000 | 4 |" in table


def test_the_context_study_runs_a_source_seeds_pair_into_its_own_folder(carded_sources, tmp_path, monkeypatch):
    from offroad_sim.adaptation.config import AdaptConfig
    from offroad_sim.adaptation.context import measure_context
    from offroad_sim.sources.context_data import context_explorer
    from offroad_sim.sources.loading import load_sources

    pairs = tuple((f / "model.zip", f / "transition.pt") for f in carded_sources)
    monkeypatch.setattr(protocol, "SOURCE_SEEDS", {0: pairs})
    benchmark.main(["context", "--source-seed", "0", "--out", str(tmp_path), "--frictions", "0.6", "--seeds", "2",
                    "--trials", "2", "--max-trials", "2", "--workers", "1"])  # fmt: skip
    files = sorted(p.name for p in (tmp_path / "context-sources0").iterdir())
    assert files == [f"{t}-seed2-trials2.json" for t in ("concrete-preset", "grass-preset", "rock-0.6", "rock-preset")]
    assert not (tmp_path / "context").exists() and not (tmp_path / "sources.json").exists()
    unit = json.loads((tmp_path / "context-sources0" / "rock-0.6-seed2-trials2.json").read_text())
    act = context_explorer(2, AdaptConfig().explorer_noise)
    alone = measure_context(load_sources(list(pairs)), "rock", 0.6, act, 2, 2, progress=False)
    assert unit["weights"] == pytest.approx(alone.weights.tolist())


def test_episodes_to_success_is_the_first_iteration_at_the_target_success():
    from offroad_sim.adaptation.claims import episodes_to_success, lfs_episodes

    curve = [{"episodes": 12, "success": 0.1}, {"episodes": 25, "success": 0.7}, {"episodes": 37, "success": 0.9}]
    assert episodes_to_success(curve, 0.7) == 25 and episodes_to_success(curve, 0.95) is None
    rows = [row("CARoL", 0, 7), row("CARoL", 1, 10)]
    assert lfs_episodes(rows, "rock-0.60", {(0, 0): curve, (1, 0): curve}) == {"pairs": 2, "never": 1,
                                                                               "median_episodes": 25.0}  # fmt: skip


def test_the_protocol_eta_is_the_one_chosen_on_the_training_targets():
    from offroad_sim.constants import REPO_DIR

    chosen = json.loads((REPO_DIR / "benchmarks/results/online/eta.json").read_text())["eta"]
    assert protocol.QUALITY_ETA == chosen


def test_the_context_claim_counts_pairs_whose_weights_rise_with_friction():
    from offroad_sim.adaptation.claims import context_weights

    def carol(seed, friction, weight):
        return {"method": "CARoL", "friction": friction, "weight_concrete": weight, "pipeline_seed": seed,
                "source_seed": 0}  # fmt: skip

    rows = [carol(0, 0.45, 0.0), carol(0, 0.60, 0.4), carol(0, 0.85, 1.0),  # rises
            carol(1, 0.45, 0.2), carol(1, 0.60, 0.1), carol(1, 0.85, 0.9),  # dips at 0.60
            carol(2, 0.45, 0.0), carol(2, None, 0.9)]  # fmt: skip  # incomplete; the preset draw is no friction
    found = context_weights(rows)
    assert found["mean_weight"] == pytest.approx({0.45: 0.2 / 3, 0.60: 0.25, 0.85: 0.95})
    assert (found["pairs_complete"], found["pairs_monotone"], found["spearman"]) == (2, 1, pytest.approx(1.0))


def test_carol_whole_expects_the_sources_success_in_the_proportions_of_carols_weight():
    from offroad_sim.adaptation.claims import comparisons, whole_expected

    rows = []
    for seed in range(3):
        rows += [row("CARoL", seed, 5, 0.25), row("SK concrete", seed, 8), row("SK grass", seed, 4 - seed)]
    expected = whole_expected(rows, "rock-0.60")  # 0.25 x 0.8 + 0.75 x (0.4, 0.3, 0.2)
    assert expected == pytest.approx({(0, 0): 0.5, (1, 0): 0.425, (2, 0): 0.35})
    claim = comparisons(rows, "rock-0.60")["W success: CARoL whole (expected) - CARoL"]
    assert claim["interval"]["mean"] == pytest.approx(-0.075) and claim["interval"]["n"] == 3
