"""The paper's LunarLander task grid: sources T1..T4, targets a..j as (gravity m/s^2, wind power), Table III."""

from __future__ import annotations

import math

Task = tuple[float, float]

#: Open interval gymnasium accepts for gravity (m/s^2, negative is down).
GRAVITY_RANGE = (-12.0, 0.0)
#: Closed interval of wind power the contextual lander accepts (gymnasium's recommended range).
WIND_RANGE = (0.0, 20.0)

#: Source tasks T1..T4 (g, F_w), Sec. V-B.
SOURCE_TASKS: dict[str, Task] = {"T1": (-5.0, 0.0), "T2": (-10.0, 0.0), "T3": (-5.0, 10.0), "T4": (-10.0, 10.0)}

#: Target tasks a..j (g, F_w), Fig. 5.
TARGET_TASKS: dict[str, Task] = {
    "a": (-5.0, 0.0),
    "b": (-10.0, 0.0),
    "c": (-5.0, 10.0),
    "d": (-10.0, 10.0),
    "e": (-3.0, 2.0),
    "f": (-6.0, 9.0),
    "g": (-9.0, 5.0),
    "h": (-7.0, 0.0),
    "i": (-11.0, 9.0),
    "j": (-8.0, 12.0),
}

#: The paper's Table III: contextual similarity weights (T1, T2, T3, T4) per target.
PAPER_WEIGHTS: dict[str, tuple[float, float, float, float]] = {
    "a": (0.95, 0.05, 0.00, 0.00),
    "b": (0.01, 0.98, 0.00, 0.01),
    "c": (0.06, 0.01, 0.91, 0.02),
    "d": (0.00, 0.01, 0.01, 0.98),
    "e": (0.62, 0.09, 0.28, 0.01),
    "f": (0.09, 0.00, 0.81, 0.10),
    "g": (0.19, 0.37, 0.18, 0.26),
    "h": (0.35, 0.34, 0.22, 0.09),
    "i": (0.01, 0.12, 0.10, 0.77),
    "j": (0.13, 0.17, 0.29, 0.41),
}


#: The source task each of the targets a..d repeats (the sanity rows of Table III).
OWN_TARGET: dict[str, str] = {
    target: source for target, task in TARGET_TASKS.items() for source, own in SOURCE_TASKS.items() if task == own
}


def in_source_hull(task: Task) -> bool:
    """True if (g, F_w) lies in the (closed) rectangle spanned by the source tasks."""
    gs = [g for g, _ in SOURCE_TASKS.values()]
    ws = [w for _, w in SOURCE_TASKS.values()]
    g, w = task
    return min(gs) <= g <= max(gs) and min(ws) <= w <= max(ws)


def target_task(name: str) -> Task:
    """The (g, F_w) of target ``name``: a named target (a..j) or a task written out as "g,F_w" (e.g. "-7.5,4";
    `target_name` gives the canonical spelling). ValueError for anything else."""
    if name in TARGET_TASKS:
        return TARGET_TASKS[name]
    parts = name.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        g, w = (float(part) for part in parts)
    except ValueError:
        raise ValueError(f"expected a target a..j or g,F_w (e.g. -7.5,4), got {name!r}") from None
    if not (math.isfinite(g) and GRAVITY_RANGE[0] < g < GRAVITY_RANGE[1]):
        raise ValueError(f"target {name!r}: gravity must lie in the open interval {GRAVITY_RANGE}")
    if not (math.isfinite(w) and WIND_RANGE[0] <= w <= WIND_RANGE[1]):
        raise ValueError(f"target {name!r}: wind power must lie in [{WIND_RANGE[0]:g}, {WIND_RANGE[1]:g}]")
    return g, w


def target_name(text: str) -> str:
    """The canonical name of a target given as a..j or "g,F_w": a..j unchanged, "g,F_w" as f"{g:g},{F_w:g}"
    (so "-7.50, 4.0" and "-7.5,4" name the same runs). ValueError as `target_task`."""
    text = text.strip()
    if text in TARGET_TASKS:
        return text
    g, w = target_task(text)
    return f"{g:g},{w:g}"


def ordered_targets(names: list[str] | set[str] | dict[str, object]) -> list[str]:
    """``names`` in report order: the named targets in a..j order, then the written-out ones by (g, F_w)."""
    named = [t for t in TARGET_TASKS if t in names]
    return named + sorted((t for t in names if t not in TARGET_TASKS), key=target_task)
