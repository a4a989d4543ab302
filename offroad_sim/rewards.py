"""Reward terms, one small function each. The env sums scale * term and reports each in info."""

from __future__ import annotations

import math

TILT_LIMIT = math.radians(4.0)
"""Roll or pitch beyond this (radians) is penalised: 4 degrees, the low end of the 4-10 degree range the
paper's real-world results compare (its reward: "penalties for large roll and pitch angles"). The first
version penalised only angles beyond 30 degrees, which typical driving (about 5 degrees) never reaches, so
roll and pitch were not something the policies optimised. Above the limit the penalty is linear, so a
climb costs in proportion to how steep and how long it is (docs/results/offroad.md)."""


def progress(previous_distance: float, distance: float) -> float:
    """Metres gained toward the goal during the step (negative when moving away)."""
    return previous_distance - distance


def tilt(roll: float, pitch: float) -> float:
    """Radians by which |roll| and |pitch| exceed TILT_LIMIT, summed (0 when both are within it)."""
    return max(0.0, abs(roll) - TILT_LIMIT) + max(0.0, abs(pitch) - TILT_LIMIT)


def indicator(event: bool) -> float:
    """1.0 when the event (goal reached, rollover, off map, timeout, divergence) happened this step."""
    return 1.0 if event else 0.0
