"""The shipped CarRacing sources: they load as carol sources on the task's spaces, their transition models read
(speed, gyroscope), the shipped weights were made with these models, and a policy drives the same on a rerun."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("Box2D", reason="needs the box2d extra")

import carol  # noqa: E402
from experiments.carracing.context import model_digests  # noqa: E402
from experiments.carracing.env import make_car_racing  # noqa: E402
from experiments.carracing.settings import SPEED_GYRO_DIMS  # noqa: E402
from experiments.carracing.sources import evaluate_returns  # noqa: E402
from experiments.carracing.tasks import SOURCE_TASKS  # noqa: E402

REPO = Path(__file__).resolve().parents[3]
ROOT = REPO / "policies" / "carracing"
WEIGHTS = REPO / "benchmarks" / "results" / "carracing" / "weights.json"


@pytest.fixture(scope="module")
def sources() -> list[carol.Source]:
    return [carol.load_source(ROOT / name) for name in SOURCE_TASKS]


def test_sources_fit_the_task(sources):
    env = make_car_racing(1.0)
    carol.check_sources(sources, env.observation_space, env.action_space)
    for source in sources:
        model = source.transition_model
        assert model is not None and tuple(model.input_dims) == tuple(model.target_dims) == SPEED_GYRO_DIMS


def test_shipped_weights_were_made_with_the_shipped_models():
    assert json.loads(WEIGHTS.read_text())["transition_models"] == model_digests(ROOT)


def test_an_episode_repeats_exactly(sources):
    model = sources[1].model
    first = evaluate_returns(model, SOURCE_TASKS["T2"], 1, seed=123)
    assert evaluate_returns(model, SOURCE_TASKS["T2"], 1, seed=123) == first
    assert np.isfinite(first).all()
