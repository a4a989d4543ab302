"""Names and paths shared across offroad_sim (MuJoCo Playground style: one place for magic strings)."""

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
ASSETS_DIR = PACKAGE_DIR / "assets"
VEHICLE_XML = ASSETS_DIR / "vehicle.xml"
REPO_DIR = PACKAGE_DIR.parent
"""The checkout (in an installed wheel: site-packages, which holds no checkout)."""


def shipped_policies_dir(package_dir: Path = PACKAGE_DIR) -> Path:
    """The shipped artifacts: offroad_sim/policies/ in an installed wheel (package data), else the checkout's
    policies/ (a source tree or an editable install)."""
    installed = package_dir / "policies"
    return installed if installed.is_dir() else package_dir.parent / "policies"


POLICIES_DIR = shipped_policies_dir()
"""Where the shipped sources (concrete/, grass/) and the terrain encoder (swae/) live."""

ENV_ID = "offroad_sim/OffroadNav-v0"

TERRAIN_HFIELD = "terrain"
TERRAIN_GEOM = "terrain"
TERRAIN_BASE_DEPTH = 0.2
"""Thickness of the heightfield's solid base below elevation 0 (metres)."""

CHASSIS_BODY = "chassis"
ROOT_JOINT = "root"
WHEELS = ("fl", "fr", "rl", "rr")
STEER_ACTUATORS = ("fl_steer", "fr_steer")
DRIVE_ACTUATORS = tuple(f"{w}_drive" for w in WHEELS)
WHEEL_GEOMS = tuple(f"{w}_wheel" for w in WHEELS)

WHEEL_RADIUS = 0.055
"""Wheel radius (metres); must match vehicle.xml."""
WHEELBASE = 0.32
"""Front-to-rear axle distance (metres); must match vehicle.xml."""
TRACK = 0.26
"""Left-to-right wheel distance (metres); must match vehicle.xml."""
MAX_STEER = 0.5
"""Largest steering angle of the virtual centre wheel (radians)."""

RERUN_SPAWN = "spawn"
"""The --rerun value that opens a Rerun viewer instead of writing a .rrd file."""
