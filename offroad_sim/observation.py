"""The layout of OffroadNav's observation vector: the one place every index into it comes from."""

from __future__ import annotations

from offroad_sim.terrain_code import CODE_DIM

TERRAIN_CODE = slice(0, CODE_DIM)
"""obs[0:16]: the terrain code of the footprint ahead, in [-1, 1]."""
HEADING_ERROR = CODE_DIM
"""obs[16]: heading error / pi, in [-1, 1] (angle from the car's heading to the goal, positive = left)."""
SPEED = CODE_DIM + 1
"""obs[17]: forward speed / v_max, clipped to [-2, 2]."""
OBS_DIM = CODE_DIM + 2
"""Length of the observation."""
STRUCTURE = {"terrain_code": TERRAIN_CODE, "heading_error": HEADING_ERROR, "speed": SPEED}
"""Name -> index or slice (`OffroadNavEnv.observation_structure`, Gymnasium v5 style)."""
