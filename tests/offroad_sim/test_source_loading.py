"""Loading sources for OffroadNav: what a caller can catch when a source cannot be used."""

import json
import shutil
from pathlib import Path

import pytest

from offroad_sim.sources.loading import MissingSourceError, SourceError, load_sources, source_friction
from runkit.errors import UsageError

SHIPPED = Path(__file__).resolve().parents[2] / "policies"


def test_a_missing_model_file_is_a_file_not_found_error_and_a_usage_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="model.zip") as caught:
        load_sources([tmp_path])
    assert isinstance(caught.value, MissingSourceError) and isinstance(caught.value, UsageError)


def test_an_unreadable_model_is_a_value_error_naming_the_file(tmp_path):
    (tmp_path / "model.zip").write_bytes(b"not a zip")
    (tmp_path / "source.json").write_text(json.dumps({"algorithm": "ppo"}))
    with pytest.raises(ValueError, match="model.zip") as caught:
        load_sources([tmp_path])
    assert isinstance(caught.value, SourceError) and not isinstance(caught.value, FileNotFoundError)


def test_source_friction_reads_the_card_and_refuses_an_unreadable_one(tmp_path):
    assert source_friction(SHIPPED / "grass") == 0.4
    assert source_friction(tmp_path) is None  # no card
    shutil.copy(SHIPPED / "grass" / "model_card.json", tmp_path / "model_card.json")
    card = json.loads((tmp_path / "model_card.json").read_text())
    card["friction"] = "slippery"
    (tmp_path / "model_card.json").write_text(json.dumps(card))
    with pytest.raises(ValueError, match="model_card.json"):
        source_friction(tmp_path)


def test_the_shipped_sources_load():
    assert [source.name for source in load_sources([SHIPPED / "concrete", SHIPPED / "grass"])] == ["concrete", "grass"]
