"""`python -m offroad_sim.adapt --weights FILE.json`: weights computed elsewhere (the JSON of `python -m carol
weights`) replace the context trials, through the command line and the Python API; a file for other sources is
refused before any work."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from carol import DataReport, WeightsReport
from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.adaptation.run import adapt
from offroad_sim.cli.adapt import main

TINY = ["--iterations", "1", "--episodes-per-iteration", "1", "--eval-episodes", "1", "--no-plus", "--workers", "1",
        "--no-progress"]  # fmt: skip


def weights_file(path: Path, names: list[str], weights: list[float]) -> Path:
    """A weights JSON as `python -m carol weights --json` writes it, for sources `names`."""
    data = DataReport(600, 6, {name: 0.0 for name in names})
    interval = [[w - 0.05, w + 0.05] for w in weights]
    report = WeightsReport(names, [0.5] * len(names), weights, interval, 0.9, 0.1, "huber", "robot/run-v0", data)
    path.write_text(json.dumps(report.to_dict()))
    return path


def test_weights_from_a_file_are_used(tiny_sources: list[Path], tmp_path: Path) -> None:
    given = weights_file(tmp_path / "w.json", ["grass", "concrete"], [0.7, 0.3])  # not in the sources' order
    out = tmp_path / "run"
    main(["--sources", *map(str, tiny_sources), "--weights", str(given), "--out", str(out), *TINY])
    (recorded,) = json.loads((out / "weights.json").read_text())
    np.testing.assert_allclose(recorded["weights"], [0.3, 0.7])
    np.testing.assert_allclose(recorded["errors"], [0.5, 0.5])
    assert recorded["context_transitions"] == 600
    assert json.loads((out / "config.json").read_text())["config"]["weights_file"] == str(given)


def test_the_python_api_takes_the_file_too(tiny_sources: list[Path], tmp_path: Path) -> None:
    given = weights_file(tmp_path / "w.json", ["concrete", "grass"], [0.9, 0.1])
    cfg = AdaptConfig(weights_file=given, iterations=1, episodes_per_iteration=1, eval_episodes=1, plus=False)
    (run,) = adapt(cfg, tiny_sources, [0], tmp_path / "run", progress=False, workers=1)
    np.testing.assert_allclose(run.context.weights, [0.9, 0.1])
    np.testing.assert_allclose(run.context.interval, [[0.85, 0.95], [0.05, 0.15]])
    assert run.context.trials == 6 and run.context.transitions == 600


@pytest.mark.parametrize(
    ("names", "weights", "message"),
    [(["concrete", "rock"], [0.5, 0.5], "but the sources are"), (["concrete", "grass"], [0.5, 0.6], "sum to 1")],
)
def test_a_file_for_other_sources_is_refused(
    tiny_sources: list[Path], tmp_path: Path, refusal, names: list[str], weights: list[float], message: str
) -> None:
    given = weights_file(tmp_path / "w.json", names, weights)
    out = tmp_path / "run"
    err = refusal(main, ["--sources", *map(str, tiny_sources), "--weights", str(given), "--out", str(out), *TINY])
    assert "--weights" in err and message in err and not out.exists()
    assert "no such file" in refusal(main, ["--sources", *map(str, tiny_sources), "--weights",
                                            str(tmp_path / "none.json"), "--out", str(out)])  # fmt: skip
