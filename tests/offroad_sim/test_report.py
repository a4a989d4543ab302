"""The adaptation run's summary.md, built from a small synthetic result (no adaptation is run)."""

import numpy as np
import pytest

from offroad_sim.adaptation.config import AdaptConfig
from offroad_sim.adaptation.context import ContextWeights
from offroad_sim.adaptation.methods import methods
from offroad_sim.adaptation.pipeline import SeedResult
from offroad_sim.adaptation.report import method_note, summary_markdown
from offroad_sim.episodes import EpisodeResult

SOURCES = ["concrete", "grass"]


def episode(success: bool, time: float = 20.0) -> EpisodeResult:
    return EpisodeResult(
        seed=0, success=success, outcome="success" if success else "timeout", steps=100, time=time,
        episode_return=1.0, mean_abs_roll=2.0, mean_abs_pitch=3.0, max_abs_roll=4.0, max_abs_pitch=5.0,
        friction=0.65, terrain_seed=0,
    )  # fmt: skip


def synthetic_run(seed: int, names: list[str]) -> SeedResult:
    """Every method succeeds in one of two episodes, but LfS, which never succeeds."""
    context = ContextWeights(np.array([0.1, 0.2]), np.array([0.6, 0.4]), 4000, 40, np.array([[0.5, 0.7], [0.3, 0.5]]))
    results = {name: [episode(name != "LfS", 12.0), episode(False)] for name in names}
    curves = {name: [{"iteration": 1, "episodes": 8, "env_steps": 800, "success": 0.5, "reward": 1.0}]
              for name in names if not name.startswith("SK ")}  # fmt: skip
    return SeedResult(seed, context, context.weights, curves, results, {"total_s": 3.0})


@pytest.fixture
def summary() -> str:
    cfg = AdaptConfig(eval_episodes=2, lfs_multiplier=3, fixed_weights=(0.3,))
    table = [m.name for m in methods(cfg, 2, np.array([0.6, 0.4]))]
    names = [f"SK {s}" for s in SOURCES] + table
    runs = [synthetic_run(seed, names) for seed in (0, 1)]
    return summary_markdown(cfg, "python -m offroad_sim.adapt --target rock", SOURCES, runs)


def test_every_row_of_the_table_is_explained_in_one_line(summary):
    evaluation = summary.split("## Held-out evaluation")[1].split("## Headline")[0]
    rows = [line.split("|")[1].strip() for line in evaluation.splitlines() if line.startswith("| ")][1:]
    legend = {line[4:].split("**")[0] for line in summary.splitlines() if line.startswith("- **")}
    assert set(rows) == legend
    assert {"SK concrete", "SK grass", "CARoL", "CARoL+", "PD", "LfS", "fixed w=0.3", "LfS x3"} <= legend


def test_the_headline_compares_carol_with_the_best_source_and_pd_per_seed(summary):
    headline = summary.split("## Headline")[1]
    rows = [line for line in headline.splitlines() if line.startswith("| ") and not line.startswith("| seed")]
    assert len(rows) == 2  # one per seed
    assert [cell.strip() for cell in rows[0].split("|")[1:-1]] == ["0", "0.50", "SK concrete 0.50", "+0.00", "+0.00"]


def test_a_method_without_successes_reads_no_successes_not_nan(summary):
    assert "nan" not in summary
    lfs = next(line for line in summary.splitlines() if line.startswith("| LfS |"))
    assert "0/4" in lfs and "no successes" in lfs
    carol = next(line for line in summary.splitlines() if line.startswith("| CARoL |"))
    assert "12.00 +- 0.00" in carol


def test_the_summary_links_the_curves(summary):
    assert "(curves.png)" in summary


def test_an_unknown_method_has_no_note():
    with pytest.raises(KeyError):
        method_note("Mystery")
