"""Task configuration of OffroadNav, apart from algorithm hyperparameters (MuJoCo Playground style)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class RewardScales:
    """Signed weight of each reward term; reward = sum(scale * term). Terms are defined in rewards.py."""

    progress: float = 1.0
    """Per metre gained toward the goal."""
    tilt: float = -0.1
    """Per radian of roll and pitch beyond 4 degrees, per step. A 30-degree climb of 1 s costs about 0.45, a
    third of what arriving 1 s later costs in discounted return (about 1.4 with the goal bonus), so where
    friction allows it a climb beats a long detour; at -0.3 random driving paid so much more than standing
    still (-23 against -5.5 per episode) that PPO learned to stand still (docs/results/offroad.md)."""
    goal: float = 10.0
    """Once, on reaching the goal."""
    rollover: float = -10.0
    """Once, when roll or pitch exceeds the rollover limit."""
    off_map: float = -10.0
    """Once, when the car leaves the map."""
    timeout: float = -5.0
    """Once, when the time limit truncates the episode."""
    diverged: float = -10.0
    """Once, when the physics diverges."""


@dataclass(frozen=True)
class OffroadNavConfig:
    """Everything about the navigation task that is not the terrain or the vehicle model."""

    control_hz: float = 10.0
    """Control (env step) rate, Hz; physics runs at the MJCF timestep (5 ms) in between."""
    time_limit: float = 30.0
    """Episode length before truncation, seconds."""
    v_max: float = 2.0
    """Target speed commanded by action[1] = +1, m/s."""
    v_min: float = -0.5
    """Target speed commanded by action[1] = -1, m/s (reverse)."""
    goal_distance: tuple[float, float] = (6.0, 10.0)
    """Range of the straight-line start-to-goal distance, metres (terrains without a route only)."""
    goal_radius: float = 0.5
    """Success when the car's centre is this close to the goal (horizontal distance), metres."""
    start_heading_spread: float = 2 * math.pi / 3
    """Largest |angle| between the start heading and the direction to the goal, radians. At +-120 degrees
    many episodes open with a hard turn, where the car's grip decides between a slide and a rollover."""
    map_margin: float = 1.0
    """Start and goal keep this far from the map edge, metres; a terrain kind's route is used only where it
    does."""
    off_map_margin: float = 0.3
    """The episode ends when the car's centre comes this close to the map edge, metres."""
    rollover_limit: float = math.radians(70.0)
    """|roll| or |pitch| beyond this (radians) ends the episode as a rollover."""
    settle_time: float = 0.5
    """Seconds of physics with zero commands after placing the car, so it rests on its wheels."""
    terrain_resample_every: int = 10
    """A new terrain geometry every this many episodes (reset with a seed always draws one)."""
    start_goal_pairs: tuple[tuple[float, float, float, float], ...] | None = None
    """Optional fixed list of (start x, start y, goal x, goal y) in metres; one is drawn per episode. It
    replaces the terrain kind's route (`terrains.generators.Generator.route`) where there is one."""
    rewards: RewardScales = field(default_factory=RewardScales)

    def __post_init__(self) -> None:
        if self.control_hz <= 0 or self.time_limit <= 0:
            raise ValueError("control_hz and time_limit must be positive")
        if not self.v_min < self.v_max:
            raise ValueError(f"need v_min < v_max, got {self.v_min} and {self.v_max}")
        low, high = self.goal_distance
        if not 0 < low <= high:
            raise ValueError(f"goal_distance must satisfy 0 < low <= high, got {self.goal_distance}")
        if self.terrain_resample_every < 1:
            raise ValueError("terrain_resample_every must be >= 1")

    @property
    def max_episode_steps(self) -> int:
        """Env steps before truncation."""
        return round(self.time_limit * self.control_hz)
