"""Tracking latency: steps after a friction change until the concrete source's weight crosses to the new side.

A trace holds, per step t (0: after the reset), the friction under the wheels that the next step's physics uses
and the concrete source's weight after step t. The ground's side is concrete where the friction is at least
ORACLE_THRESHOLD; the weight's side is concrete where it exceeds 1/2. A change at t (the side differs from
t - 1's) is tracked after d steps, the least d >= 0 with the weight at t + d on the new side while the ground
stays on it; a change that the ground leaves again, or the episode ends on, first is not tracked (censored).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from offroad_sim.online.protocol import ORACLE_THRESHOLD


def crossing_latencies(friction: Sequence[float], weight: Sequence[float]) -> tuple[list[int], int]:
    """(latency in steps of every tracked change, number of censored changes) of one episode's trace."""
    ground = np.asarray(friction) >= ORACLE_THRESHOLD
    side = np.asarray(weight) > 0.5
    if ground.shape != side.shape:
        raise ValueError(f"friction and weight traces differ in length: {ground.shape} and {side.shape}")
    changes = np.flatnonzero(ground[1:] != ground[:-1]) + 1
    ends = [*changes[1:], len(ground)] if len(changes) else []
    latencies, censored = [], 0
    for start, end in zip(changes, ends, strict=True):
        hit = np.flatnonzero(side[start:end] == ground[start])
        if len(hit):
            latencies.append(int(hit[0]))
        else:
            censored += 1
    return latencies, censored


def median_latency(latencies: Sequence[int]) -> float | None:
    """The median of `latencies` (steps), None without any."""
    return float(np.median(latencies)) if len(latencies) else None
