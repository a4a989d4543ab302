"""Reward terms, one small function each. The env sums scale * term and reports each in info."""

from __future__ import annotations

import math

TILT_LIMIT = math.radians(30.0)
"""Roll or pitch beyond this (radians) is penalised."""


def progress(previous_distance: float, distance: float) -> float:
    """Metres gained toward the goal during the step (negative when moving away)."""
    return previous_distance - distance


def tilt(roll: float, pitch: float) -> float:
    """Radians by which |roll| and |pitch| exceed TILT_LIMIT, summed (0 when both are within it)."""
    return max(0.0, abs(roll) - TILT_LIMIT) + max(0.0, abs(pitch) - TILT_LIMIT)


def indicator(event: bool) -> float:
    """1.0 when the event (goal reached, rollover, off map, timeout, divergence) happened this step."""
    return 1.0 if event else 0.0
