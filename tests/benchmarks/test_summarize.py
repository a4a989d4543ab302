"""benchmarks.summarize on a tiny synthetic offroad_sim.benchmark folder: rows carry the units' numbers,
flat and alike in their columns; bad input is a one-line error (exit code 2) that overwrites nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from benchmarks import summarize


def premise_unit(source: str, terrain: str, outcomes: dict[str, int]) -> dict:
    episodes = sum(outcomes.values())
    return {"source": f"policies/{source}", "terrain": terrain, "time_s": 1.0, "episodes": [],
            "summary": {"episodes": episodes, "success_rate": outcomes.get("success", 0) / episodes,
                        "success_ci95": [0.1, 0.9], "roll_mean": 3.0, "roll_std": 1.0, "pitch_mean": 4.0,
                        "pitch_std": 1.0, "time_mean": 5.0, "time_std": 1.0, "outcomes": outcomes}}  # fmt: skip


def context_unit(friction: float | None, seed: int) -> dict:
    return {"terrain": "rock", "friction": friction, "seed": seed, "sources": ["concrete", "grass"],
            "source_frictions": [0.9, 0.4], "target_dims": 4,
            "budget": {"trials": 40, "max_trials": 320, "width": 0.2}, "errors": [2.0, 1.5],
            "weights": [0.25, 0.75], "transitions": 100, "trials": 40,
            "interval": [[0.2, 0.3], [0.7, 0.8]], "width": 0.1, "time_s": 1.0}  # fmt: skip


@pytest.fixture
def results(tmp_path: Path) -> Path:
    folder = tmp_path / "offroad"
    units = {"premise/grass-rock-4.json": premise_unit("grass", "rock", {"success": 1, "rollover": 3}),
             "premise/concrete-rock-4.json": premise_unit("concrete", "rock", {"success": 2, "timeout": 2}),
             "context/rock-0.5-seed1.json": context_unit(0.5, 1),
             "context/rock-preset-seed0.json": context_unit(None, 0)}  # fmt: skip
    for name, unit in units.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_text(json.dumps(unit))
    return folder


def test_the_summary_holds_one_flat_row_per_unit_with_the_units_numbers(results: Path):
    summarize.main(["offroad", "--results", str(results)])
    summary = json.loads((results / "summary.json").read_text())
    premise, context = summary["premise"], summary["context"]
    assert [(r["source"], r["terrain"]) for r in premise] == [("concrete", "rock"), ("grass", "rock")]
    assert premise[0]["success_rate"] == 0.5 and (premise[0]["success_low"], premise[0]["success_high"]) == (0.1, 0.9)
    # every row has the same columns: an outcome a unit never saw counts 0
    assert {r["outcome_rollover"] for r in premise} == {0, 3} and {r["outcome_timeout"] for r in premise} == {2, 0}
    assert len({tuple(r) for r in premise}) == 1 and len({tuple(r) for r in context}) == 1
    assert [(r["friction"], r["seed"]) for r in context] == [(0.5, 1), (None, 0)]
    assert context[0]["weight_grass"] == 0.75 and context[0]["weight_concrete_low"] == 0.2
    assert context[0]["error_concrete"] == 2.0 and context[0]["budget_max_trials"] == 320
    rows = premise + context
    assert all(not isinstance(v, (dict, list)) for r in rows for v in r.values())


def test_the_same_units_give_the_same_file(results: Path, tmp_path: Path):
    summarize.main(["offroad", "--results", str(results), "--out", str(tmp_path / "a.json")])
    summarize.main(["offroad", "--results", str(results), "--out", str(tmp_path / "b.json")])
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()


def test_an_existing_output_is_kept_without_force(results: Path, capsys):
    out = results / "summary.json"
    out.write_text("kept")
    with pytest.raises(SystemExit) as exit_:
        summarize.main(["offroad", "--results", str(results)])
    assert exit_.value.code == 2 and out.read_text() == "kept"
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    summarize.main(["offroad", "--results", str(results), "--force"])
    assert json.loads(out.read_text())["premise"]


@pytest.mark.parametrize("damage", ["empty", "unreadable", "missing field", "no folder"])
def test_bad_results_are_a_one_line_error(results: Path, tmp_path: Path, capsys, damage: str):
    folder = results
    if damage == "empty":
        folder = tmp_path / "empty"
        folder.mkdir()
    elif damage == "unreadable":
        (results / "context" / "rock-0.5-seed1.json").write_text("{not json")
    elif damage == "missing field":
        (results / "premise" / "grass-rock-4.json").write_text(json.dumps({"source": "x", "terrain": "rock"}))
    else:
        folder = tmp_path / "absent"
    with pytest.raises(SystemExit) as exit_:
        summarize.main(["offroad", "--results", str(folder)])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert not (folder / "summary.json").exists()
