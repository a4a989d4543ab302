"""Names and paths shared across offroad_sim (MuJoCo Playground style: one place for magic strings)."""

from pathlib import Path
from xml.etree import ElementTree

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

VEHICLE = "car"
"""The vehicle MJCF's model name: attaching it to the arena prefixes its names with "car/"."""


def vehicle_name(name: str) -> str:
    """The composed model's name of the vehicle element `name` ("chassis" -> "car/chassis")."""
    return f"{VEHICLE}/{name}"


CHASSIS_BODY = vehicle_name("")
"""The chassis body: the attachment frame "car/" (it carries the free joint and the chassis geoms)."""
ROOT_JOINT = vehicle_name("")
"""The chassis free joint (an attachment frame's joint takes the frame's name)."""
CHASSIS_GEOM = vehicle_name("chassis")
ROOF_GEOM = vehicle_name("roof")
WHEELS = ("fl", "fr", "rl", "rr")
KNUCKLE_BODIES = tuple(vehicle_name(f"{w}_knuckle") for w in WHEELS)
DRIVE_JOINTS = tuple(vehicle_name(f"{w}_drive") for w in WHEELS)
STEER_ACTUATORS = (vehicle_name("fl_steer"), vehicle_name("fr_steer"))
DRIVE_ACTUATORS = DRIVE_JOINTS
"""The wheel-speed servos carry their joints' names."""
WHEEL_GEOMS = tuple(vehicle_name(f"{w}_wheel") for w in WHEELS)
SENSORS = {name: vehicle_name(name) for name in ("gyro", "accelerometer", "velocimeter", "orientation", "position")}
"""Short name -> the composed model's name of the IMU sensors (all at the chassis centre, site "car/imu")."""
CAMERAS = {"chase": vehicle_name("chase"), "top": vehicle_name("top")}
"""Render camera -> the composed model's camera: behind and above the chassis, or above it looking down."""


def vehicle_geometry(path: Path = VEHICLE_XML) -> tuple[float, float, float]:
    """(wheel radius, wheelbase, track) in metres, read from the vehicle MJCF at `path`: the "wheel" default
    class's sphere radius, the x distance of the front-left and rear-left knuckles and the y distance of the
    front-left and front-right knuckles."""
    root = ElementTree.parse(path).getroot()
    radius = float(root.findall("./default/default[@class='wheel']/geom")[0].get("size", ""))
    pos = {body.get("name"): [float(v) for v in body.get("pos", "").split()] for body in root.iter("body")}
    return radius, pos["fl_knuckle"][0] - pos["rl_knuckle"][0], pos["fl_knuckle"][1] - pos["fr_knuckle"][1]


WHEEL_RADIUS, WHEELBASE, TRACK = vehicle_geometry()
"""Wheel radius, front-to-rear axle distance and left-to-right wheel distance, metres: read from vehicle.xml,
the one place they are written."""
MAX_STEER = 0.5
"""Largest steering angle of the virtual centre wheel (radians)."""

RERUN_SPAWN = "spawn"
"""The --rerun value that opens a Rerun viewer instead of writing a .rrd file."""
