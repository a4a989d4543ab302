"""The layout of OffroadNav's observation vector: the one place every index into it comes from."""

from __future__ import annotations

from offroad_sim.terrain_code import CODE_DIM

TERRAIN_CODE = slice(0, CODE_DIM)
"""obs[0:16]: the terrain code of the footprint ahead, in [-1, 1]."""
HEADING_ERROR = CODE_DIM
"""obs[16]: heading error / pi, in [-1, 1] (angle from the car's heading to the goal, positive = left)."""
SPEED = CODE_DIM + 1
"""obs[17]: forward (body-x) speed / v_max, clipped to [-2, 2]."""
LATERAL_SPEED = CODE_DIM + 2
"""obs[18]: sideways (body-y, positive left) speed / v_max, clipped to [-2, 2]: how much the car slides."""
YAW_RATE = CODE_DIM + 3
"""obs[19]: angular velocity about body z / YAW_RATE_SCALE, clipped to [-2, 2] (positive turning left)."""
ROLL = CODE_DIM + 4
"""obs[20]: sin(roll), in [-1, 1] (positive: left side up)."""
PITCH = CODE_DIM + 5
"""obs[21]: sin(pitch), in [-1, 1] (positive: nose down)."""
WHEEL_SLIP = CODE_DIM + 6
"""obs[22]: (mean wheel rim speed - forward speed) / v_max, clipped to [-2, 2]: wheel spin (positive) or
skid (negative)."""
OBS_DIM = CODE_DIM + 7
"""Length of the observation."""

YAW_RATE_SCALE = 4.0
"""Yaw rate that maps to 1 in obs[19], rad/s (a full-lock turn at 2 m/s is about 3.4 rad/s)."""
BOUNDS = {HEADING_ERROR: 1.0, SPEED: 2.0, LATERAL_SPEED: 2.0, YAW_RATE: 2.0, ROLL: 1.0, PITCH: 1.0, WHEEL_SLIP: 2.0}
"""Index -> the bound of |obs[index]| (the terrain code is in [-1, 1])."""

PROPRIOCEPTION = (SPEED, LATERAL_SPEED, YAW_RATE, ROLL, PITCH, WHEEL_SLIP)
"""The car's own motion and attitude: what it feels, not where it is or what lies ahead."""

STRUCTURE: dict[str, int | slice] = {
    "terrain_code": TERRAIN_CODE,
    "heading_error": HEADING_ERROR,
    "speed": SPEED,
    "lateral_speed": LATERAL_SPEED,
    "yaw_rate": YAW_RATE,
    "roll": ROLL,
    "pitch": PITCH,
    "wheel_slip": WHEEL_SLIP,
}
"""Name -> index or slice (`OffroadNavEnv.observation_structure`, Gymnasium v5 style)."""
