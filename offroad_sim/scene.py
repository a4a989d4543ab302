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

from collections.abc import Callable

import mujoco
import numpy as np
from dm_control import mjcf

from offroad_sim import constants as C
from terrains import TerrainSpec
from terrains.mesh import DEFAULT_COLORS, KIND_COLORS

DROP_HEIGHT = 0.3
"""Height of the chassis centre in the model's default pose (`qpos0`), metres; every reset places the car."""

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
    terrain geom has priority 1, so tire-terrain (and chassis-terrain) sliding friction is exactly the
    terrain's. The terrain's colour is the middle of its kind's mesh colours (terrains.mesh.KIND_COLORS).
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
    arena.asset.add("material", name="ground", specular=0.1, shininess=0.1)
    low, high = KIND_COLORS.get(spec.kind, DEFAULT_COLORS)
    arena.worldbody.add(
        "geom", name=C.TERRAIN_GEOM, type="hfield", hfield=C.TERRAIN_HFIELD, contype=1, conaffinity=2, condim=3,
        priority=1, friction=[spec.friction, 0.005, 0.0001], material="ground",
        rgba=[(a + b) / 510 for a, b in zip(low, high, strict=True)] + [1.0],
    )  # fmt: skip
    arena.worldbody.add("light", name="sun", pos=[0, 0, 10], dir=[0, 0, -1], type="directional")
    return arena


def compose(spec: TerrainSpec, vehicle: mjcf.RootElement | None = None) -> mjcf.RootElement:
    """The arena of `spec` with `vehicle` (default: a fresh `vehicle_model()`) attached on a free joint.

    The vehicle's model name is set to `constants.VEHICLE` ("car"), so its elements are named "car/...".
    """
    arena = arena_model(spec)
    vehicle = vehicle or vehicle_model()
    vehicle.model = C.VEHICLE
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
    """The tire-terrain sliding friction (dimensionless): the only place it reaches MuJoCo. The terrain geom
    has the higher priority, so every contact with it uses exactly this value."""
    model.geom_friction[model.geom(C.TERRAIN_GEOM).id, 0] = friction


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
