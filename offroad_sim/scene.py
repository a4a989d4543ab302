"""Build the MuJoCo model: the vehicle MJCF plus a heightfield terrain whose geom owns tire friction."""

from __future__ import annotations

import mujoco
import numpy as np

from offroad_sim import constants as C
from terrains import TerrainSpec


def disable_mujoco_log_file() -> None:
    """Stop MuJoCo from writing MUJOCO_LOG.TXT into the working directory (warnings still go to stderr)."""
    config = mujoco.MjLogConfig.get()
    config.logto_file = False
    config.set()


def build_model(spec: TerrainSpec, heights: np.ndarray) -> mujoco.MjModel:
    """Compile vehicle + terrain for the layout of `spec` (size, resolution, height scale).

    The heightfield has the resolution of `spec`; its data and friction are (re)written by `set_terrain`,
    so one model serves every terrain of the same layout.

    Friction rule: MuJoCo combines two geoms' friction by element-wise maximum unless one has higher
    `priority`, which then imposes its own. The terrain geom gets priority 1, so tire-terrain (and
    chassis-terrain) sliding friction is exactly the terrain's friction.
    """
    disable_mujoco_log_file()
    mj_spec = mujoco.MjSpec.from_file(str(C.VEHICLE_XML))
    ny, nx = spec.shape
    mj_spec.add_hfield(
        name=C.TERRAIN_HFIELD,
        size=[spec.size_x / 2, spec.size_y / 2, spec.height_scale, C.TERRAIN_BASE_DEPTH],
        nrow=ny,
        ncol=nx,
        userdata=np.zeros(ny * nx).tolist(),
    )
    mj_spec.worldbody.add_geom(
        name=C.TERRAIN_GEOM,
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname=C.TERRAIN_HFIELD,
        contype=1,
        conaffinity=2,
        condim=3,
        priority=1,
        friction=[spec.friction, 0.005, 0.0001],
        rgba=[0.55, 0.5, 0.42, 1.0],
    )
    mj_spec.worldbody.add_light(pos=[0, 0, 10], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    model = mj_spec.compile()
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
