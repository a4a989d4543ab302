"""Context trials recorded as a Minari dataset: read back with Minari's own API they are the simulator's
transitions, and `python -m carol weights` on them gives the weights of the context step on the same trials."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from carol.cli import main as carol_main
from offroad_sim import seeds
from offroad_sim.adaptation.context import measure_context
from offroad_sim.env import OffroadNavEnv
from offroad_sim.observation import OBS_DIM
from offroad_sim.sources.context_data import collect_episodes, context_explorer
from offroad_sim.sources.loading import load_sources
from offroad_sim.sources.recording import observation_layout, record_context_dataset

minari = pytest.importorskip("minari")

ROOT = Path(__file__).resolve().parents[2]
SOURCES = [ROOT / "policies" / "concrete", ROOT / "policies" / "grass"]
DATASET = "offroad/rock-mu060-v0"


@pytest.fixture(scope="module")
def datasets_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A Minari storage folder holding DATASET: 3 context trials on rock at friction 0.6, seed 0."""
    path = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("MINARI_DATASETS_PATH", str(path))
        record_context_dataset(DATASET, "rock", 0.6, 3, 0)
    return path


@pytest.fixture
def minari_path(datasets_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(datasets_path))
    return datasets_path


def test_round_trip_through_minari_gives_the_simulators_transitions(minari_path: Path) -> None:
    dataset = minari.load_dataset(DATASET)
    episodes = list(dataset.iterate_episodes())
    reset_seeds = seeds.phase_seeds(seeds.TARGET_CONTEXT, 0, 3)
    direct, _ = collect_episodes(OffroadNavEnv(terrain="rock", friction=0.6), context_explorer(0), reset_seeds,
                                 progress=False)  # fmt: skip
    obs = np.concatenate([e.observations[:-1] for e in episodes])
    nxt = np.concatenate([e.observations[1:] for e in episodes])
    actions = np.concatenate([e.actions for e in episodes])
    np.testing.assert_array_equal(obs, direct.obs)
    np.testing.assert_array_equal(actions, direct.actions)
    np.testing.assert_array_equal(nxt, direct.next_obs)
    assert len(episodes) == 3 and dataset.total_steps == len(direct)
    for e in episodes:
        np.testing.assert_allclose(e.infos["friction"], 0.6)
        assert len(e.infos["friction"]) == len(e) + 1
        assert e.terminations[-1] or e.truncations[-1]


def test_metadata_describe_the_observation_layout(minari_path: Path) -> None:
    metadata = minari.load_dataset(DATASET).storage.metadata
    layout = metadata["observation_layout"]
    assert layout == observation_layout()
    covered = sorted(i for start, stop in layout.values() for i in range(start, stop))
    assert covered == list(range(OBS_DIM))
    assert metadata["context"] == {"terrain": "rock", "friction": 0.6, "trials": 3, "seed": 0,
                                   "explorer": "manoeuvres"}  # fmt: skip


def test_carol_weights_on_the_dataset_equal_the_context_step(minari_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "w.json"
    carol_main(["weights", "--sources", *map(str, SOURCES), "--dataset", DATASET, "--json", str(out)])
    report = json.loads(out.read_text())
    found = measure_context(load_sources(SOURCES), "rock", 0.6, context_explorer(0), 3, 0, progress=False)
    np.testing.assert_allclose(report["weights"], found.weights, rtol=0, atol=1e-9)
    np.testing.assert_allclose(report["errors"], found.errors, rtol=0, atol=1e-9)
    np.testing.assert_allclose(report["interval"], found.interval, rtol=0, atol=1e-9)
    assert report["data"]["transitions"] == found.transitions and report["data"]["episodes"] == 3


def test_an_existing_dataset_is_kept(minari_path: Path) -> None:
    before = minari.load_dataset(DATASET).total_steps
    with pytest.raises(ValueError, match="exists already"):
        record_context_dataset(DATASET, "grass", 1.0, 1, 5)
    assert minari.load_dataset(DATASET).total_steps == before


def test_a_malformed_id_is_refused_before_driving(minari_path: Path) -> None:
    with pytest.raises(ValueError, match="Malformed dataset ID"):
        record_context_dataset("offroad/rock-0.6-v0", "rock", 0.6, 1, 0)
