"""The friction an episode draws is the friction MuJoCo's contacts use, read from the contacts themselves.

`info["friction"]` is the spec's number; this checks what reaches the solver: every wheel-terrain contact
after a reset carries the episode's friction, on a new geometry (seeded reset) and on a kept geometry with
a newly drawn friction (unseeded reset within `terrain_resample_every`).
"""

import mujoco
import numpy as np
import pytest

from offroad_sim import constants as C
from offroad_sim.env import OffroadNavEnv


def _wheel_contact_frictions(env: OffroadNavEnv) -> list[float]:
    terrain = env.model.geom(C.TERRAIN_GEOM).id
    wheels = {env.model.geom(name).id for name in C.WHEEL_GEOMS}
    frictions = []
    for i in range(env.data.ncon):
        contact = env.data.contact[i]
        if {int(contact.geom1), int(contact.geom2)} & wheels and terrain in (contact.geom1, contact.geom2):
            frictions.append(float(contact.friction[0]))
    return frictions


@pytest.mark.parametrize("preset", ["concrete", "grass", "rock"])
def test_wheel_contacts_carry_the_episode_friction(preset):
    env = OffroadNavEnv(terrain=preset)
    seen = []
    for reset in (lambda: env.reset(seed=11), env.reset, env.reset):  # new geometry, then kept geometry
        _, info = reset()
        mujoco.mj_forward(env.model, env.data)  # contacts of the state reset returned
        frictions = _wheel_contact_frictions(env)
        assert len(frictions) >= 4, "every wheel should touch the ground after settling"
        np.testing.assert_allclose(frictions, info["friction"], rtol=0, atol=1e-12)
        seen.append(info["friction"])
    low, high = env.preset.friction_range
    assert all(low <= f <= high for f in seen)
    if low < high:  # a range preset draws a new friction per episode, and the contacts follow it
        assert len(set(seen)) == len(seen)


def test_a_friction_override_reaches_the_contacts():
    env = OffroadNavEnv(terrain="rock", friction=0.3)
    env.reset(seed=3)
    mujoco.mj_forward(env.model, env.data)
    np.testing.assert_allclose(_wheel_contact_frictions(env), 0.3, rtol=0, atol=1e-12)
