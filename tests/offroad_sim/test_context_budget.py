"""The sequential context budget of offroad_sim.adaptation.context.measure_context: it doubles the trials while
the weights' bootstrap interval is wide, stops at its cap, and a stop at the first batch is the fixed budget."""

import numpy as np
import pytest


@pytest.fixture(scope="module")
def sources(tiny_sources):
    from offroad_sim.sources.loading import load_sources

    return load_sources(tiny_sources)


def measure(sources, trials, **budget):
    from offroad_sim.adaptation.context import measure_context
    from offroad_sim.sources.context_data import context_explorer

    return measure_context(sources, "rock", 0.6, context_explorer(3), trials, 3, progress=False, **budget)


def test_a_wide_interval_doubles_the_trials_up_to_the_cap_on_one_stream_of_episodes(sources):
    """width 0 is never met by an interval of nonzero width: 2 -> 4 -> 5 trials, the same episodes and errors as
    a fixed budget of 5; the point weights lie inside their interval."""
    grown = measure(sources, 2, max_trials=5, width=0.0)
    fixed = measure(sources, 5)
    assert grown.trials == fixed.trials == 5 and grown.transitions == fixed.transitions
    np.testing.assert_array_equal(grown.errors, fixed.errors)
    np.testing.assert_array_equal(grown.interval, fixed.interval)
    assert np.all(grown.interval[:, 0] <= grown.weights + 1e-12)
    assert np.all(grown.weights <= grown.interval[:, 1] + 1e-12)


def test_one_episode_gives_no_interval(sources):
    """The bootstrap resamples episodes: one episode says nothing about their spread (width 0), which is why
    the first batch must hold several (AdaptConfig.context_trials)."""
    assert measure(sources, 1).width == 0.0


def test_a_met_width_stops_at_the_first_batch_and_round_trips(sources):
    from offroad_sim.adaptation.context import ContextWeights

    found = measure(sources, 2, max_trials=8, width=1.0)
    assert found.trials == 2 and 0.0 <= found.width <= 1.0
    again = ContextWeights.from_dict({**found.to_dict(), "time_s": 1.0})
    np.testing.assert_array_equal(again.weights, found.weights)
    np.testing.assert_array_equal(again.interval, found.interval)
    assert again.trials == found.trials and again.width == found.width


def test_a_cap_below_the_first_batch_is_refused(sources):
    with pytest.raises(ValueError, match="max_trials"):
        measure(sources, 4, max_trials=2)
