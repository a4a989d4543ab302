"""The reset-seed ranges of the phases never overlap (offroad_sim.seeds is their one definition)."""

import itertools

import pytest

from offroad_sim import seeds

RANGES = {
    "card_eval": (seeds.CARD_EVAL, 1),  # one range for every card (no run seed)
    "train_eval": (seeds.TRAIN_EVAL, 1),
    "source_context": (seeds.SOURCE_CONTEXT, 100),
    "target_context": (seeds.TARGET_CONTEXT, 100),
    "adaptation": (seeds.ADAPTATION, 100),
    "held_out_eval": (seeds.HELD_OUT_EVAL, 100),
    "quality_trials": (seeds.QUALITY_TRIALS, 100),
    "context_extension": (seeds.CONTEXT_EXTENSION, 100),
}


def _span(start: int, run_seeds: int) -> range:
    return range(start, start + seeds.PIPELINE_STRIDE * run_seeds)


def test_phase_ranges_are_disjoint_for_100_run_seeds_of_up_to_1000_episodes():
    for (a, (start_a, n_a)), (b, (start_b, n_b)) in itertools.combinations(RANGES.items(), 2):
        span_a, span_b = _span(start_a, n_a), _span(start_b, n_b)
        assert span_a.stop <= span_b.start or span_b.stop <= span_a.start, (a, b)


def test_phase_seeds_of_different_run_seeds_do_not_overlap():
    first = seeds.phase_seeds(seeds.TARGET_CONTEXT, 0, seeds.PIPELINE_STRIDE)
    second = seeds.phase_seeds(seeds.TARGET_CONTEXT, 1, 20)
    assert first[-1] < second[0] and first[0] == seeds.TARGET_CONTEXT and second[0] == 301_000


def test_a_phase_longer_than_the_stride_is_refused():
    with pytest.raises(ValueError, match="at most 1000"):
        seeds.phase_seeds(seeds.HELD_OUT_EVAL, 0, seeds.PIPELINE_STRIDE + 1)


def test_context_seeds_continue_the_phase_past_the_stride():
    assert seeds.context_seeds(3, 320) == seeds.phase_seeds(seeds.TARGET_CONTEXT, 3, 320)
    stream = seeds.context_seeds(3, 1280)
    assert stream[:1000] == seeds.phase_seeds(seeds.TARGET_CONTEXT, 3, 1000)
    assert stream[1000:] == seeds.phase_seeds(seeds.CONTEXT_EXTENSION, 3, 280) and len(set(stream)) == 1280
    with pytest.raises(ValueError, match="at most 2000"):
        seeds.context_seeds(0, 2001)
