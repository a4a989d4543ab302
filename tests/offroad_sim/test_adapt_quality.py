"""`python -m offroad_sim.adapt --quality-eta ETA`: CARoL's weights tilted by each source's success in its quality
trials on the target (carol.quality_weights); 0 is plain CARoL."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from carol.quality import quality_weights, source_advantages
from offroad_sim.cli.adapt import main

TINY = ["--context-trials", "2", "--iterations", "1", "--episodes-per-iteration", "1", "--eval-episodes", "1",
        "--no-plus", "--workers", "1", "--no-progress"]  # fmt: skip


def test_quality_weights_follow_the_quality_trials(tiny_sources: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "run"
    main(["--sources", *map(str, tiny_sources), "--quality-eta", "3", "--quality-episodes", "2", "--out", str(out),
          *TINY])  # fmt: skip
    (recorded,) = json.loads((out / "weights.json").read_text())
    (quality,) = [json.loads(p.read_text()) for p in out.rglob("quality.json")]
    successes = quality["successes"]
    assert [len(s) for s in successes] == [2, 2] and all(x in (0.0, 1.0) for s in successes for x in s)
    expected = quality_weights(np.array(recorded["errors"]), source_advantages(successes), 0.1, 3.0)
    np.testing.assert_allclose(recorded["carol_weights"], expected)
    assert json.loads((out / "config.json").read_text())["config"]["quality_eta"] == 3.0
    assert json.loads((out / "results.json").read_text())[0]["timings"]["quality_s"] > 0


def test_plain_carol_runs_no_quality_trials(tiny_sources: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "run"
    main(["--sources", *map(str, tiny_sources), "--out", str(out), *TINY])
    (recorded,) = json.loads((out / "weights.json").read_text())
    assert recorded["carol_weights"] == recorded["weights"]
    assert not list(out.rglob("quality.json"))


def test_quality_needs_measured_context(tiny_sources: list[Path], tmp_path: Path, refusal) -> None:
    given = tmp_path / "w.json"
    given.write_text("{}")
    args = ["--sources", *map(str, tiny_sources), "--weights", str(given), "--quality-eta", "1", "--out",
            str(tmp_path / "run")]  # fmt: skip
    assert "cannot be used with --weights" in refusal(main, args)
    assert not (tmp_path / "run").exists()
    assert "--quality-eta: expected" in refusal(main, ["--sources", *map(str, tiny_sources), "--quality-eta", "-1"])
    too_many = ["--sources", *map(str, tiny_sources), "--quality-episodes", "1001", "--out", str(tmp_path / "run")]
    assert "at most 1000" in refusal(main, too_many)
    assert not (tmp_path / "run").exists()
