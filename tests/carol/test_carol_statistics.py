"""Seed-level bootstrap intervals: known answers, pairing, determinism, bad input."""

import numpy as np
import pytest

import carol
from carol import bootstrap_mean, paired_difference


def test_constant_values_give_a_degenerate_interval():
    interval = bootstrap_mean([0.7] * 5)
    assert (interval.mean, interval.low, interval.high, interval.n) == (pytest.approx(0.7),) * 3 + (5,)


def test_interval_brackets_the_mean_narrows_with_seeds_and_is_deterministic():
    rng = np.random.default_rng(0)
    few, many = rng.normal(0.5, 0.1, 5), rng.normal(0.5, 0.1, 80)
    a, b = bootstrap_mean(few), bootstrap_mean(many)
    assert a.low <= a.mean <= a.high and b.low <= b.mean <= b.high
    assert (b.high - b.low) < (a.high - a.low)
    assert bootstrap_mean(few) == a  # same resampling seed, same interval
    # percentile bootstrap of a mean: about mean +- 1.96 sd / sqrt(n) for many seeds
    half = 1.96 * many.std() / np.sqrt(len(many))
    assert (b.high - b.low) / 2 == pytest.approx(half, rel=0.15)


def test_paired_difference_keeps_the_pairing():
    base = np.linspace(0.2, 0.9, 10)  # seeds differ a lot, the methods differ by exactly 0.05 on each
    diff = paired_difference(base + 0.05, base)
    assert diff.mean == pytest.approx(0.05) and diff.low == pytest.approx(0.05) and diff.high == pytest.approx(0.05)
    assert diff.excludes_zero
    unpaired_width = bootstrap_mean(base + 0.05).high - bootstrap_mean(base + 0.05).low
    assert unpaired_width > 0.1  # the seed spread the pairing removes


@pytest.mark.parametrize("bad", [[], [np.nan, 1.0], [[1.0, 2.0]]])
def test_bad_input_is_refused(bad):
    with pytest.raises(ValueError):
        bootstrap_mean(bad)
    with pytest.raises(ValueError):
        paired_difference([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="level"):
        bootstrap_mean([1.0], level=1.0)


def test_a_verdict_needs_the_minimum_number_of_seeds():
    # Every seed agrees in sign, so every bootstrap interval excludes 0; below the minimum that is no evidence.
    for n in range(1, carol.MIN_SEEDS_FOR_VERDICT):
        diff = carol.paired_difference([1.0 + k for k in range(n)], [0.0] * n)
        assert diff.excludes_zero and carol.verdict(diff) == "undecided", n
    n = carol.MIN_SEEDS_FOR_VERDICT
    assert carol.verdict(carol.paired_difference([1.0 + k for k in range(n)], [0.0] * n)) == "supported"
    assert carol.verdict(carol.paired_difference([0.0] * n, [1.0 + k for k in range(n)])) == "contradicted"
    assert carol.verdict(carol.paired_difference([0.0] * n, [1.0 + k for k in range(n)]), False) == "supported"
    assert carol.verdict(carol.paired_difference([1.0, -1.0] * 3, [0.0] * 6)) == "undecided"  # straddles 0
    assert carol.verdict(carol.paired_difference([1.0, 2.0], [0.0, 0.0]), min_seeds=2) == "supported"
    assert carol.verdict(None) == "undecided"


def test_t_interval_is_the_student_t_formula_and_none_below_two_values():
    import math

    from scipy import stats

    from carol import t_interval

    found = t_interval([1.0, 2.0, 4.0], level=0.9)
    half = stats.t.ppf(0.95, 2) * stats.tstd([1.0, 2.0, 4.0]) / math.sqrt(3)
    assert (found.mean, found.n, found.level) == (7 / 3, 3, 0.9)
    assert found.low == pytest.approx(7 / 3 - half) and found.high == pytest.approx(7 / 3 + half)
    assert t_interval([0.5]) is None
