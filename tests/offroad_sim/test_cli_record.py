"""`python -m offroad_sim.context record`: context trials written as a Minari dataset, refused before any trial
for a bad or existing id, and read by `python -m carol weights` to the weights `context weights` prints."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from carol.cli import main as carol_main
from offroad_sim.cli.context import main as context_main

minari = pytest.importorskip("minari")

ROOT = Path(__file__).resolve().parents[2]
SOURCES = [str(ROOT / "policies" / "concrete"), str(ROOT / "policies" / "grass")]
DATASET = "offroad/rock-mu060-v0"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A Minari storage folder holding DATASET, written by the command: 2 trials on rock at friction 0.6."""
    path = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("MINARI_DATASETS_PATH", str(path))
        context_main(["record", "--terrain", "rock", "--friction", "0.6", "--trials", "2", "--dataset", DATASET,
                      "--no-progress"])  # fmt: skip
    return path


def test_record_writes_the_trials(recorded: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(recorded))
    dataset = minari.load_dataset(DATASET)
    assert dataset.total_episodes == 2 and dataset.total_steps > 0
    assert dataset.storage.metadata["context"]["friction"] == 0.6


@pytest.mark.parametrize(
    ("dataset", "message"),
    [("offroad/rock-0.6-v0", "Malformed dataset ID"), (DATASET, "exists already")],
)
def test_a_bad_or_existing_id_is_refused_writing_nothing(
    recorded: Path, monkeypatch: pytest.MonkeyPatch, refusal, dataset: str, message: str
) -> None:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(recorded))
    before = sorted(str(p.relative_to(recorded)) for p in recorded.rglob("*"))
    steps = minari.load_dataset(DATASET).total_steps
    err = refusal(context_main, ["record", "--terrain", "grass", "--trials", "1", "--dataset", dataset])
    assert message in err
    assert sorted(str(p.relative_to(recorded)) for p in recorded.rglob("*")) == before
    assert minari.load_dataset(DATASET).total_steps == steps


def test_carol_weights_on_the_dataset_equal_context_weights_on_the_trials(
    recorded: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(recorded))
    from_data, from_sim = tmp_path / "carol.json", tmp_path / "context.json"
    carol_main(["weights", "--sources", *SOURCES, "--dataset", DATASET, "--json", str(from_data)])
    context_main(["weights", "--sources", *SOURCES, "--terrains", "rock", "--frictions", "0.6", "--trials", "2",
                  "--max-trials", "2", "--seeds", "0", "--workers", "1", "--json", str(from_sim)])  # fmt: skip
    data, (row,) = json.loads(from_data.read_text()), json.loads(from_sim.read_text())["rows"]
    assert data["sources"] == json.loads(from_sim.read_text())["sources"]
    np.testing.assert_allclose(data["weights"], row["weights"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(data["interval"], row["interval"], rtol=0, atol=1e-9)
    assert data["data"]["transitions"] == row["transitions"] and data["data"]["episodes"] == row["trials"] == 2
