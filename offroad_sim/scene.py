"""Compose the MuJoCo model with dm_control.mjcf: a terrain arena (physics options, heightfield, light, sky)
with the vehicle MJCF attached to it. The Gymnasium env and the dm_control front end compile it.

    root = compose(spec)                                    # an mjcf.RootElement: edit it before compiling
    root.worldbody.add("geom", name="rock", type="sphere", size=[0.3], pos=[2, 0, 0.3], contype=1, conaffinity=2)
    root.find("body", "car/").add("camera", name="wheel_cam", pos=[0.2, 0.15, 0], xyaxes=[1, 0, 0, 0, 0, 1])
    model = compile_model(root)                             # or OffroadNavEnv(..., scene=my_compose)

The vehicle is its own model (offroad_sim/assets/vehicle.xml, `vehicle_model()`); `compose(spec, vehicle)`
attaches another one, which must provide the names in offroad_sim.constants (sensors, actuators, wheel
geoms, cameras). Attachment prefixes the vehicle's names ("car/chassis") and turns its worldbody into the
attachment frame "car/", which gets the free joint.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numba
import numpy as np
from dm_control import mjcf

from offroad_sim import constants as C
from terrains import TerrainSpec
from terrains.friction import friction_at, friction_tint
from terrains.mesh import DEFAULT_COLORS, KIND_COLORS

DROP_HEIGHT = 0.3
"""Height of the chassis centre in the model's default pose (`qpos0`), metres; every reset places the car."""
TERRAIN_PRIORITY, WHEEL_PRIORITY = 1, 2
"""MuJoCo contact priorities: the higher one's friction (and condim, solref, solimp) is the contact's. The wheels
own tire-ground friction (so that each wheel can feel its own cell of a friction map); the terrain owns the
friction of every other car geom touching it."""
GROUND_TEXTURE = "ground"
"""The terrain's 2-D texture: white, or the friction map's tint (`paint_friction`); drawing only."""
TEXEL = 0.1
"""Side of a ground texel, metres (a layout's map cell, terrains.friction.MAP_CELL)."""

Scene = Callable[[TerrainSpec], mjcf.RootElement]
"""Builds the MJCF model for a terrain layout: `compose`, or a function that edits what it returns."""


def disable_mujoco_log_file() -> None:
    """Stop MuJoCo from writing MUJOCO_LOG.TXT into the working directory (warnings still go to stderr)."""
    config = mujoco.MjLogConfig.get()
    config.logto_file = False
    config.set()


def vehicle_model() -> mjcf.RootElement:
    """A fresh copy of the car (offroad_sim/assets/vehicle.xml) as an MJCF model."""
    return mjcf.from_path(str(C.VEHICLE_XML))


def arena_model(spec: TerrainSpec) -> mjcf.RootElement:
    """The world without a vehicle, for the layout of `spec` (size, resolution, height scale, friction).

    Physics at 5 ms with the implicitfast integrator; the heightfield starts flat (its data and friction are
    written in place by `set_heights` and `set_friction`). Friction rule: MuJoCo combines two geoms'
    friction by element-wise maximum unless one has a higher `priority`, which then imposes its own; the
    terrain geom has TERRAIN_PRIORITY, above the chassis', so chassis-terrain sliding friction is exactly the
    terrain's (tire-ground friction is the wheels', see `compose`). The terrain's colour is the middle of its
    kind's mesh colours (terrains.mesh.KIND_COLORS), times its texture (`paint_friction`), white unless the
    terrain has a friction map.
    """
    arena = mjcf.RootElement(model="offroad")
    arena.compiler.angle = "radian"
    arena.compiler.autolimits = True
    arena.option.timestep = 0.005
    arena.option.integrator = "implicitfast"
    arena.asset.add(
        "texture", name="sky", type="skybox", builtin="gradient", rgb1=[0.6, 0.75, 0.9], rgb2=[0.2, 0.3, 0.45],
        width=256, height=256,
    )  # fmt: skip
    ny, nx = spec.shape
    arena.asset.add(
        "hfield", name=C.TERRAIN_HFIELD, nrow=ny, ncol=nx,
        size=[spec.size_x / 2, spec.size_y / 2, spec.height_scale, C.TERRAIN_BASE_DEPTH],
    )  # fmt: skip
    arena.asset.add(
        "texture", name=GROUND_TEXTURE, type="2d", builtin="flat", rgb1=[1, 1, 1], rgb2=[1, 1, 1],
        width=max(1, round(spec.size_x / TEXEL)), height=max(1, round(spec.size_y / TEXEL)),
    )  # fmt: skip
    arena.asset.add("material", name="ground", texture=GROUND_TEXTURE, specular=0.1, shininess=0.1)
    low, high = KIND_COLORS.get(spec.kind, DEFAULT_COLORS)
    arena.worldbody.add(
        "geom", name=C.TERRAIN_GEOM, type="hfield", hfield=C.TERRAIN_HFIELD, contype=1, conaffinity=2, condim=3,
        priority=TERRAIN_PRIORITY, friction=[spec.friction, 0.005, 0.0001], material="ground",
        rgba=[(a + b) / 510 for a, b in zip(low, high, strict=True)] + [1.0],
    )  # fmt: skip
    arena.worldbody.add("light", name="sun", pos=[0, 0, 10], dir=[0, 0, -1], type="directional")
    return arena


def compose(spec: TerrainSpec, vehicle: mjcf.RootElement | None = None) -> mjcf.RootElement:
    """The arena of `spec` with `vehicle` (default: a fresh `vehicle_model()`) attached on a free joint.

    The vehicle's model name is set to `constants.VEHICLE` ("car"), so its elements are named "car/...". Its
    wheel geoms get WHEEL_PRIORITY and the terrain's friction vector, so a wheel-terrain contact has exactly
    the terrain's parameters with the wheel's sliding friction (`set_friction`, `WheelFriction`).
    """
    arena = arena_model(spec)
    vehicle = vehicle or vehicle_model()
    vehicle.model = C.VEHICLE
    terrain = arena.find("geom", C.TERRAIN_GEOM)
    for name in C.WHEEL_GEOMS:
        wheel = vehicle.find("geom", name.removeprefix(f"{C.VEHICLE}/"))
        wheel.priority, wheel.friction = WHEEL_PRIORITY, list(terrain.friction)
    frame = arena.attach(vehicle)
    frame.pos = [0.0, 0.0, DROP_HEIGHT]
    frame.add("freejoint")
    return arena


def compile_model(root: mjcf.RootElement) -> mujoco.MjModel:
    """Compile an MJCF model (with its assets) to an MjModel."""
    disable_mujoco_log_file()
    return mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())


def build_model(spec: TerrainSpec, heights: np.ndarray, scene: Scene | None = None) -> mujoco.MjModel:
    """Compile `scene(spec)` (default `compose`) and write `heights` and `spec.friction` into it.

    One model serves every terrain of the same layout: `set_terrain` rewrites heightfield and friction.
    """
    model = compile_model((scene or compose)(spec))
    set_terrain(model, spec, heights)
    return model


def set_terrain(model: mujoco.MjModel, spec: TerrainSpec, heights: np.ndarray) -> None:
    """Write `heights` and `spec.friction` into the compiled model in place (`set_heights`, `set_friction`)."""
    set_heights(model, spec, heights)
    set_friction(model, spec.friction)


def set_friction(model: mujoco.MjModel, friction: float) -> None:
    """The ground's sliding friction (dimensionless), for the terrain geom and every wheel geom: every contact
    with the terrain then uses exactly this value. `WheelFriction` then changes the wheels' alone."""
    model.geom_friction[[model.geom(name).id for name in (C.TERRAIN_GEOM, *C.WHEEL_GEOMS)], 0] = friction


@numba.njit(nogil=True, cache=True)
def _wheel_friction(geom_xpos: np.ndarray, geom_friction: np.ndarray, wheels: np.ndarray, values: np.ndarray,
                    layout: np.ndarray) -> float:  # fmt: skip
    """Write into geom_friction[w, 0], for each wheel geom w, the map value of the cell under geom_xpos[w]'s
    (x, y); return their mean. `values`: the map row-major; layout: (cols, rows, half_x, half_y, cols/size_x,
    rows/size_y) as in terrains.friction.cell_index."""
    cols, rows, half_x, half_y, per_x, per_y = layout[0], layout[1], layout[2], layout[3], layout[4], layout[5]
    total = 0.0
    for k in range(wheels.shape[0]):
        w = wheels[k]
        col = min(max(math.floor((geom_xpos[w, 0] + half_x) * per_x), 0.0), cols - 1.0)
        row = min(max(math.floor((geom_xpos[w, 1] + half_y) * per_y), 0.0), rows - 1.0)
        mu = values[int(row * cols + col)]
        geom_friction[w, 0] = mu
        total += mu
    return total / wheels.shape[0]


class WheelFriction:
    """The friction map of `spec` applied to the wheels: `apply` gives each wheel geom the sliding friction of
    the map cell under its centre (the contact point is within WHEEL_RADIUS x sin(slope) of it, 2.8 cm on a
    30 degree flank) and returns their mean."""

    def __init__(self, model: mujoco.MjModel, spec: TerrainSpec) -> None:
        grid = spec.friction_grid()
        if grid is None:
            raise ValueError("the terrain has no friction map")
        rows, cols = grid.shape
        self.wheels = np.array([model.geom(name).id for name in C.WHEEL_GEOMS])
        self.values = np.ascontiguousarray(grid.ravel())
        self.layout = np.array([cols, rows, spec.size_x / 2, spec.size_y / 2, cols / spec.size_x, rows / spec.size_y])

    def apply(self, geom_xpos: np.ndarray, geom_friction: np.ndarray) -> float:
        """Write the wheels' frictions into `geom_friction` (the model's) from their positions in `geom_xpos`
        (the data's, metres); the mean of the four (dimensionless)."""
        return _wheel_friction(geom_xpos, geom_friction, self.wheels, self.values, self.layout)


def paint_friction(model: mujoco.MjModel, spec: TerrainSpec) -> int:
    """Paint the ground texture with the tint of `spec`'s friction map (terrains.friction.friction_tint of
    white; all white without a map); drawing only. Returns the texture's id (to upload it to a renderer)."""
    texture = model.texture(GROUND_TEXTURE).id
    width, height = int(model.tex_width[texture]), int(model.tex_height[texture])
    grid = spec.friction_grid()
    rgb = np.full((height, width, 3), 255, dtype=np.uint8)
    if grid is not None:  # texel row 0 is drawn at +y, the far edge of the heightfield's row order
        x = -spec.size_x / 2 + (np.arange(width) + 0.5) * (spec.size_x / width)
        y = spec.size_y / 2 - (np.arange(height) + 0.5) * (spec.size_y / height)
        mu = friction_at(grid, spec.size_x, spec.size_y, *np.meshgrid(x, y))
        rgb[:] = friction_tint(np.full(3, 255.0), mu).round().astype(np.uint8)
    start = model.tex_adr[texture]
    model.tex_data[start : start + rgb.size] = rgb.ravel()
    return texture


def set_heights(model: mujoco.MjModel, spec: TerrainSpec, heights: np.ndarray) -> None:
    """Write `heights` (metres, shape `spec.shape`) into the compiled model's heightfield in place.

    MuJoCo's world elevation is `hfield_data * size[2]`; the model's size[2] is `spec.height_scale`.
    """
    hfield_id = model.hfield(C.TERRAIN_HFIELD).id
    nrow, ncol = model.hfield_nrow[hfield_id], model.hfield_ncol[hfield_id]
    if heights.shape != (nrow, ncol):
        raise ValueError(f"heightmap shape {heights.shape} does not match the model's ({nrow}, {ncol})")
    if not np.isclose(model.hfield_size[hfield_id, 2], spec.height_scale):
        raise ValueError("the terrain's height_scale differs from the model's; rebuild the model")
    start = model.hfield_adr[hfield_id]
    model.hfield_data[start : start + nrow * ncol] = np.clip(heights / spec.height_scale, 0.0, 1.0).ravel()
