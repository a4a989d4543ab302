"""MuJoCo off-road driving simulator: terrains + a 1/10-scale 4WD car + the OffroadNav Gymnasium task.

Importing the package registers `offroad_sim/OffroadNav-v0` with Gymnasium (nothing else happens at
import time; MuJoCo's log file is turned off when a model is built).
"""

import gymnasium

from offroad_sim.constants import ENV_ID

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="offroad_sim.env:OffroadNavEnv")

__all__ = ["ENV_ID"]
