"""`python -m offroad_sim.benchmark compare-runs`: two sets of adapt runs, method against method, paired by
pipeline seed, with a Student-t interval over the seeds."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from scipy import stats

from offroad_sim.adaptation.compare_runs import compare_runs
from offroad_sim.cli.benchmark import main


def fake_run(folder: Path, seed: int, success: dict[str, float], episodes: int = 50, target: str = "rock") -> Path:
    """A run folder whose results.json gives each method of `success` that success rate at one seed."""
    folder.mkdir(parents=True)
    config = {"target": target, "friction": None, "eval_episodes": episodes}
    (folder / "config.json").write_text(json.dumps({"command": "python -m offroad_sim.adapt", "config": config}))
    summary = {m: {"episodes": episodes, "success_rate": s, "roll_mean": 5.0, "pitch_mean": 4.0 + s}
               for m, s in success.items()}  # fmt: skip
    entries = [{"seed": seed, "summary": summary, "curves": {}, "timings": {}}, {"wall_time_s": 1.0}]
    (folder / "results.json").write_text(json.dumps(entries))
    return folder


def test_the_difference_is_paired_by_seed_with_a_t_interval(tmp_path: Path) -> None:
    plain = {0: 0.10, 1: 0.20, 2: 0.00, 3: 0.30}
    tilted = {0: 0.50, 1: 0.70, 2: 0.30, 3: 0.70, 4: 0.90}  # differences 0.4, 0.5, 0.3, 0.4; seed 4 unpaired
    a = [fake_run(tmp_path / f"a{s}", s, {"CARoL": v, "PD": 0.5}) for s, v in plain.items()]
    b = [fake_run(tmp_path / f"b{s}", s, {"CARoL": v, "PD": 0.5}) for s, v in tilted.items()]
    result = compare_runs(a, b, "CARoL", "CARoL", ("plain", "quality"))
    success = next(c for c in result["claims"] if c["metric"] == "success")
    diffs = [tilted[s] - plain[s] for s in plain]
    half = stats.t.ppf(0.975, 3) * stats.tstd(diffs) / math.sqrt(4)
    assert success["seeds"] == [0, 1, 2, 3] and success["difference"]["n"] == 4
    assert success["difference"]["mean"] == pytest.approx(sum(diffs) / 4)
    assert success["difference"]["low"] == pytest.approx(sum(diffs) / 4 - half)
    assert success["verdict"] == "supported"
    pitch = next(c for c in result["claims"] if c["metric"] == "pitch")  # higher pitch is worse
    assert pitch["verdict"] == "contradicted"
    assert len(result["rows"]) == 2 * (4 + 5) and {r["label"] for r in result["rows"]} == {"plain", "quality"}
    assert next(r for r in result["rows"] if r["label"] == "plain" and r["pipeline_seed"] == 1)["successes"] == 10


def test_bad_input_is_one_line_and_writes_nothing(tmp_path: Path, refusal) -> None:
    run = fake_run(tmp_path / "a0", 0, {"CARoL": 0.1})
    other = fake_run(tmp_path / "b1", 1, {"CARoL": 0.2})
    out = tmp_path / "cmp.json"
    base = ["compare-runs", "--json", str(out)]
    assert "no config.json (not a finished adapt run)" in refusal(main, [*base, "--a", str(tmp_path), "--b", str(run)])
    assert "share no pipeline seed" in refusal(main, [*base, "--a", str(run), "--b", str(other)])
    assert "'LfS' is not in the runs" in refusal(main, [*base, "--a", str(run), "--b", str(run), "--method", "LfS"])
    twice = fake_run(tmp_path / "a0-again", 0, {"CARoL": 0.3})
    assert "appears in two run folders" in refusal(main, [*base, "--a", str(run), str(twice), "--b", str(run)])
    grass = fake_run(tmp_path / "grass0", 0, {"CARoL": 0.3}, target="grass")
    assert "evaluates other episodes" in refusal(main, [*base, "--a", str(run), "--b", str(grass)])
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "config.json").write_text((run / "config.json").read_text())
    (tmp_path / "broken" / "results.json").write_text("[{")
    assert "not readable as JSON" in refusal(main, [*base, "--a", str(run), "--b", str(tmp_path / "broken")])
    assert not out.exists()
    main([*base, "--a", str(run), "--b", str(run)])
    assert json.loads(out.read_text())["claims"][0]["difference"] is None  # one seed: no interval
    assert "exists" in refusal(main, [*base, "--a", str(run), "--b", str(run)])
