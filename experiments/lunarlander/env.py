"""Contextual LunarLander: gymnasium LunarLander-v3 with gravity g and a constant horizontal wind F_w.

The paper's LunarLander tasks (Sec. V-B) are points (g, F_w) with g in [-12, -2] (m/s^2, Box2D world units)
and a *time-invariant* wind of power F_w (footnote: gymnasium's own wind varies with time). Here the wind is
a constant force of F_w (N, Box2D units) in +x on the lander's centre, applied on every physics step while
neither leg touches the ground (the same gating as gymnasium's wind; no turbulence torque). Continuous
(2-D action in [-1, 1]) and discrete (4 actions) versions. Needs the optional extra: ``pip install
"gymnasium[box2d]"`` (``carol-offroad[box2d]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled
from gymnasium.wrappers import TimeLimit

try:
    from gymnasium.envs.box2d.lunar_lander import LunarLander
except (DependencyNotInstalled, ImportError) as exc:  # Box2D missing
    raise ImportError(
        'experiments.lunarlander.env needs Box2D: pip install "gymnasium[box2d]" (or the box2d extra)'
    ) from exc

from experiments.lunarlander.tasks import GRAVITY_RANGE, WIND_RANGE

__all__ = ["GRAVITY_RANGE", "WIND_RANGE", "ConstantWindLunarLander", "make_lunar_lander"]


class ConstantWindLunarLander(LunarLander):
    """LunarLander-v3 with gravity ``gravity`` and a constant wind force ``wind_power`` in +x.

    The wind is pushed on the lander before each physics step while it is airborne (neither leg in
    contact), so with ``wind_power=0`` this is exactly LunarLander-v3 with ``enable_wind=False``.
    """

    def __init__(
        self,
        *,
        gravity: float = -10.0,
        wind_power: float = 0.0,
        continuous: bool = False,
        render_mode: str | None = None,
    ) -> None:
        if not GRAVITY_RANGE[0] < gravity < GRAVITY_RANGE[1]:
            raise ValueError(f"gravity must be in the open interval {GRAVITY_RANGE}, got {gravity}")
        if not WIND_RANGE[0] <= wind_power <= WIND_RANGE[1]:
            raise ValueError(f"wind_power must be in {list(WIND_RANGE)}, got {wind_power}")
        super().__init__(render_mode=render_mode, continuous=continuous, gravity=gravity, enable_wind=False)
        self.constant_wind = float(wind_power)

        self.last_step_in_free_flight = False
        """True when neither the lander's body nor a leg touched the ground before or after the last step
        (from Box2D's contacts, `touches_ground`)."""
        self._touching = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        result = super().reset(seed=seed, options=options)
        self._touching, self.last_step_in_free_flight = self.touches_ground(), False
        return result

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        assert self.lander is not None, "call reset() before step()"
        airborne = not (self.legs[0].ground_contact or self.legs[1].ground_contact)
        if self.constant_wind > 0.0 and airborne:
            # Box2D clears applied forces after each world step, so this acts on exactly the coming step.
            self.lander.ApplyForceToCenter((self.constant_wind, 0.0), True)
        result = super().step(action)
        touched_before, self._touching = self._touching, self.touches_ground()
        self.last_step_in_free_flight = not (touched_before or self._touching)
        return result

    def touches_ground(self) -> bool:
        """True when the lander's body or a leg touches the moon now, read from Box2D's contacts.

        Gymnasium's leg flags (obs[6], obs[7]) are cleared on any EndContact of the leg, even while another
        contact of that leg persists, so a leg sliding along the terrain can read "no contact"; the engine's
        particles touch the moon too and do not count here.
        """
        car = (self.lander, *self.legs)
        for contact in self.world.contacts:
            bodies = (contact.fixtureA.body, contact.fixtureB.body)
            if contact.touching and self.moon in bodies and any(part in bodies for part in car):
                return True
        return False


def make_lunar_lander(
    gravity: float,
    wind_power: float,
    *,
    continuous: bool = True,
    max_episode_steps: int = 1000,
    render_mode: str | None = None,
) -> TimeLimit:
    """A :class:`ConstantWindLunarLander` task (g, F_w) with a time limit (LunarLander-v3's is 1000 steps)."""
    if max_episode_steps < 1:
        raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
    env = ConstantWindLunarLander(
        gravity=gravity, wind_power=wind_power, continuous=continuous, render_mode=render_mode
    )
    return TimeLimit(env, max_episode_steps=max_episode_steps)
