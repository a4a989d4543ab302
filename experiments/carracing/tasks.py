"""The paper's CarRacing tasks: road friction mu of the sources T1..T3 and of the targets a..h (Table IV)."""

from __future__ import annotations

import math

#: Source tasks T1..T3: road friction (low, medium, high).
SOURCE_TASKS: dict[str, float] = {"T1": 0.5, "T2": 1.0, "T3": 2.0}

#: Target tasks a..h: road friction.
TARGET_TASKS: dict[str, float] = {"a": 0.2, "b": 0.5, "c": 0.7, "d": 1.0, "e": 1.3, "f": 1.7, "g": 2.0, "h": 2.3}

#: The paper's Table IV: contextual similarity weights (T1, T2, T3) per target.
PAPER_WEIGHTS: dict[str, tuple[float, float, float]] = {
    "a": (1.00, 0.00, 0.00),
    "b": (0.98, 0.02, 0.00),
    "c": (0.83, 0.17, 0.00),
    "d": (0.05, 0.94, 0.01),
    "e": (0.10, 0.64, 0.26),
    "f": (0.06, 0.15, 0.79),
    "g": (0.06, 0.11, 0.83),
    "h": (0.08, 0.13, 0.79),
}


def check_friction(friction: float) -> float:
    """``friction`` if it is finite and > 0; ValueError otherwise."""
    if not (math.isfinite(friction) and friction > 0):
        raise ValueError(f"a friction must be a finite number > 0, got {friction:g}")
    return float(friction)


def target_friction(name: str) -> float:
    """The road friction of target ``name``: a named target (a..h) or a friction written out (e.g. "0.35").
    ValueError for anything else."""
    if name in TARGET_TASKS:
        return TARGET_TASKS[name]
    try:
        value = float(name)
    except ValueError:
        raise ValueError(f"unknown target {name!r}: use one of {', '.join(TARGET_TASKS)} or a friction > 0") from None
    return check_friction(value)


def target_name(text: str) -> str:
    """The canonical name of a target: a..h as given, a written-out friction as float's shortest spelling."""
    return text if text in TARGET_TASKS else repr(target_friction(text))


def target_argument(text: str) -> str:
    """argparse type of --targets: a..h or a friction > 0, as its canonical name (target_name)."""
    import argparse

    try:
        return target_name(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
