"""MuJoCo off-road driving simulator: terrains + a 1/10-scale 4WD car + the OffroadNav Gymnasium task.

Importing the package registers `offroad_sim/OffroadNav-v0` with Gymnasium and hides GLFW's "no display"
warning, which dm_control's import triggers on a headless machine (offscreen frames use EGL or OSMesa there,
see offroad_sim.render). Nothing else happens at import time; MuJoCo's log file is turned off when a model
is built.
"""

import warnings

import gymnasium

from offroad_sim.constants import ENV_ID

warnings.filterwarnings("ignore", message=r".*The DISPLAY environment variable is missing")

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="offroad_sim.env:OffroadNavEnv")

__all__ = ["ENV_ID"]
