"""Offscreen frames of the composed model through MuJoCo's OpenGL renderer.

    renderer = FrameRenderer(env.model, width=640, height=480)
    frame = renderer.render(env.data, "chase")           # uint8 (480, 640, 3), RGB
    frame = renderer.render(env.data, "overview", goal)  # the car and the goal (x, y, z, metres) in view
    renderer.close()

    env = VideoWriter(OffroadNavEnv(terrain="rock", render_mode="rgb_array"), "rock.mp4")   # a frame per step
    ... run episodes on env ...; env.close()                                                 # writes rock.mp4

The OpenGL backend is chosen when the first renderer is made, not at import: MUJOCO_GL when it names one
(egl, osmesa, glfw); otherwise GLFW where a display exists, else EGL (GPU or Mesa), else OSMesa (software).
`RenderError` says what was tried and how to fix it when none works. Nothing here runs unless a frame is
asked for: an env without a render mode never makes a renderer.

Frames are lit by a low sun (SUN_DIRECTION) and a dim headlight, so that the relief (rocks, ridge) shows
as light and shade; the goal is a disc with a pole. These are drawing settings only: the model is unchanged.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, SupportsFloat

import gymnasium as gym
import mujoco
import numpy as np

from offroad_sim import constants as C
from offroad_sim.display import has_display

if TYPE_CHECKING:
    from imageio.core.format import Format

BACKENDS = ("glfw", "egl", "osmesa")
"""MUJOCO_GL values this module can use (the MuJoCo module mujoco.<name> provides each GLContext)."""
DISABLED = ("disable", "disabled", "off", "false", "0")
"""MUJOCO_GL values that turn rendering off (MuJoCo's own list)."""
GOAL_RGBA = (1.0, 0.85, 0.1, 0.7)
"""Colour of the goal disc drawn into frames (RGBA)."""
POLE_RGBA = (1.0, 0.2, 0.1, 1.0)
"""Colour of the pole at the goal's centre (RGBA)."""
POLE_SIZE = (0.04, 0.6)
"""The goal pole's radius and half-height, metres."""
CAMERAS = ("chase", "top", "overview")
"""Render cameras: the car's own two (constants.CAMERAS) and "overview", a free camera behind and above the
car looking along the way to the goal (`overview_camera`), so that the car and the goal are in view."""
SUN_ELEVATION, SUN_AZIMUTH = 35.0, 225.0
"""Where the sun shines from, degrees: above the horizon, and anticlockwise from +x (225: the south-west)."""
HEADLIGHT = (0.25, 0.2)
"""The camera headlight's ambient and diffuse intensity (MuJoCo's default, 0.1 and 0.4, flattens the relief)."""


def sun_direction(elevation: float = SUN_ELEVATION, azimuth: float = SUN_AZIMUTH) -> np.ndarray:
    """Unit vector the sunlight travels along (world frame) for a sun at `elevation`, `azimuth` degrees."""
    el, az = np.radians(elevation), np.radians(azimuth)
    return -np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


class RenderError(RuntimeError):
    """No OpenGL backend could make an offscreen context (the message names each backend's failure)."""


class GLContext(Protocol):
    """An OpenGL context of one of MuJoCo's backends (mujoco.egl.GLContext and the others)."""

    def make_current(self) -> None: ...

    def free(self) -> None: ...


def add_cylinder(
    scene: mujoco.MjvScene, centre: Sequence[float] | np.ndarray, size: Sequence[float], rgba: Sequence[float]
) -> None:
    """Append an upright cylinder (radius, half-height, metres) centred at `centre` to `scene` (if it has room)."""
    if scene.ngeom < scene.maxgeom:
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_CYLINDER, np.array([*size, 0.0]),
            np.asarray(centre, dtype=np.float64), np.eye(3).ravel(), np.array(rgba, dtype=np.float32),
        )  # fmt: skip
        scene.ngeom += 1


def add_goal_disc(scene: mujoco.MjvScene, goal: Sequence[float], radius: float) -> None:
    """Append a flat disc of `radius` metres centred at `goal` (x, y, z, metres) and a pole standing at its
    centre to `scene` (as far as it has room)."""
    add_cylinder(scene, goal, (radius, 0.01), GOAL_RGBA)
    add_cylinder(scene, np.asarray(goal, dtype=np.float64) + [0.0, 0.0, POLE_SIZE[1]], POLE_SIZE, POLE_RGBA)


def overview_camera(car: Sequence[float], goal: Sequence[float], fovy: float) -> mujoco.MjvCamera:
    """A free camera behind and above `car` looking along the way to `goal` (x, y, z, metres), far enough
    back that both fit the vertical field of view `fovy` (degrees); turned 20 degrees off the line, so
    that the relief in between is seen from the side."""
    start = np.asarray(car, dtype=np.float64)
    way = np.asarray(goal, dtype=np.float64) - start
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = start + 0.4 * way
    camera.azimuth = float(np.degrees(np.arctan2(way[1], way[0]))) + 20.0
    camera.elevation = -30.0
    camera.distance = 0.4 * float(np.linalg.norm(way[:2])) / np.tan(np.radians(fovy) / 2) + 2.0
    return camera


def light_scene(scene: mujoco.MjvScene) -> None:
    """Set the headlight to HEADLIGHT and every other directional light to the sun (`sun_direction`)."""
    for light in scene.lights[: scene.nlight]:
        if light.headlight:
            light.ambient[:], light.diffuse[:] = HEADLIGHT[0], HEADLIGHT[1]
        elif light.type == mujoco.mjtLightType.mjLIGHT_DIRECTIONAL:
            light.dir[:] = sun_direction()


def backend_candidates() -> tuple[str, ...]:
    """The backends to try, in order (see the module docstring); RenderError when MUJOCO_GL disables or
    misnames them."""
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    if requested in DISABLED:
        raise RenderError(f"rendering is turned off (MUJOCO_GL={requested}); unset it or set it to egl or osmesa")
    if requested in BACKENDS:
        return (requested,)
    if requested:
        raise RenderError(f"MUJOCO_GL={requested} is not one of {', '.join(BACKENDS)}")
    return ("glfw", "egl", "osmesa") if has_display() else ("egl", "osmesa")


def gl_context(width: int, height: int) -> tuple[str, GLContext]:
    """(backend name, a current OpenGL context for `width` x `height` pixel frames)."""
    failures = []
    for name in backend_candidates():
        try:
            context: GLContext = importlib.import_module(f"mujoco.{name}").GLContext(width, height)
            context.make_current()
            return name, context
        except Exception as err:  # a missing library raises ImportError, OSError or AttributeError; a driver more
            failures.append(f"{name}: {type(err).__name__}: {err}".splitlines()[0])
    raise RenderError(
        "no OpenGL backend for offscreen rendering (" + "; ".join(failures) + "). Install EGL (Debian: "
        "libegl1) or OSMesa (libosmesa6), or set MUJOCO_GL to a backend that works here"
    )


class FrameRenderer:
    """Renders RGB frames of `model` from its cameras, `width` x `height` pixels.

    The model's offscreen buffer is enlarged to the frame size when it is smaller (a visual setting only).
    Shadows and reflections are off: with a software renderer (Mesa's llvmpipe behind EGL) they make a frame
    of the 400 x 400 heightfield 2-4 times slower. The heightfield and the 2-D textures (the ground's friction
    tint, offroad_sim.scene.paint_friction) are uploaded again when their data changed since the last frame
    (a new terrain). One OpenGL context per renderer; `close()` frees it.
    """

    def __init__(self, model: mujoco.MjModel, width: int = 640, height: int = 480, max_geom: int = 1000) -> None:
        if width < 1 or height < 1:
            raise ValueError(f"frame size must be positive, got {width} x {height}")
        self.model, self.width, self.height = model, width, height
        self.backend, gl = gl_context(width, height)
        self._gl: GLContext | None = gl
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._car = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, C.CHASSIS_BODY)
        self._heights = model.hfield_data.copy()  # as uploaded by MjrContext
        flat = np.flatnonzero(model.tex_type == mujoco.mjtTexture.mjTEXTURE_2D)
        self._textures = {int(t): self._texture_data(int(t)).copy() for t in flat}
        """Each 2-D texture's data as last uploaded."""
        self._viewport = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), dtype=np.uint8)

    def _texture_data(self, texture: int) -> np.ndarray:
        """The model's bytes of `texture` (a view)."""
        model = self.model
        start = model.tex_adr[texture]
        size = model.tex_width[texture] * model.tex_height[texture] * model.tex_nchannel[texture]
        return model.tex_data[start : start + size]

    def _upload_changes(self) -> None:
        """Upload the heightfield and the 2-D textures whose data changed since the last frame."""
        if not np.array_equal(self.model.hfield_data, self._heights):
            self._heights[:] = self.model.hfield_data
            for hfield in range(self.model.nhfield):
                mujoco.mjr_uploadHField(self.model, self._context, hfield)
        for texture, uploaded in self._textures.items():
            data = self._texture_data(texture)
            if not np.array_equal(data, uploaded):
                uploaded[:] = data
                mujoco.mjr_uploadTexture(self.model, self._context, texture)

    def camera_id(self, camera: str) -> int:
        """The model's id of `camera`: a render camera name ("chase", "top") or any camera's full name."""
        name = C.CAMERAS.get(camera, camera)
        camera_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        if camera_id < 0:
            raise ValueError(f"unknown camera {camera!r}; choose one of: {', '.join(CAMERAS)}")
        return camera_id

    def view(self, data: mujoco.MjData, camera: str, goal: Sequence[float] | None) -> mujoco.MjvCamera:
        """The camera of a frame of `data`: a model camera, or "overview" (which needs the `goal`)."""
        if camera != "overview":
            self._camera.fixedcamid = self.camera_id(camera)
            return self._camera
        if goal is None:
            raise ValueError("the overview camera needs the goal")
        return overview_camera(data.xpos[self._car], goal, self.model.vis.global_.fovy)

    def render(
        self, data: mujoco.MjData, camera: str, goal: Sequence[float] | None = None, goal_radius: float = 0.5
    ) -> np.ndarray:
        """A new uint8 (height, width, 3) RGB frame of `data` from `camera` (one of CAMERAS, or a model camera's
        full name), with a goal disc of `goal_radius` metres and a pole at `goal` (x, y, z, metres) when given."""
        if self._gl is None:
            raise RenderError("this renderer is closed")
        self._gl.make_current()
        self._upload_changes()
        scene, view = self._scene, self.view(data, camera, goal)
        mujoco.mjv_updateScene(self.model, data, self._option, None, view, mujoco.mjtCatBit.mjCAT_ALL, scene)
        light_scene(scene)
        if goal is not None:
            add_goal_disc(scene, goal, goal_radius)
        mujoco.mjr_render(self._viewport, scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._viewport, self._context)
        return np.flipud(self._pixels).copy()

    def close(self) -> None:
        """Free the OpenGL context (the renderer cannot render afterwards)."""
        if self._gl is not None:
            self._gl.make_current()
            self._context.free()
            self._gl.free()
            self._gl = None


class VideoWriter(gym.Wrapper):
    """Writes the frames of `env` (render_mode "rgb_array"), one after every reset and step, into one H.264
    MP4 at `fps` frames per second (default: the env's render_fps, which plays in real time).

    The file is written next to `path` as .<name>.part.mp4 and moved to `path` by `close()`; `discard()`
    deletes it instead (an interrupted or failed run leaves `path` as it was). Needs imageio and the ffmpeg
    binary of imageio-ffmpeg (project dependencies).
    """

    def __init__(self, env: gym.Env, path: str | os.PathLike[str], fps: float | None = None) -> None:
        super().__init__(env)
        if env.render_mode != "rgb_array":
            raise ValueError(f"VideoWriter needs an env with render_mode='rgb_array', got {env.render_mode!r}")
        import imageio.v2 as imageio

        self.path = Path(path)
        self._part = self.path.with_name(f".{self.path.name}.part.mp4")
        fps = fps or env.metadata["render_fps"]
        writer = imageio.get_writer(self._part, fps=fps, codec="libx264", macro_block_size=2, ffmpeg_log_level="error")
        self._writer: Format.Writer | None = writer
        self.frames = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        result = self.env.reset(**kwargs)
        self._write()
        return result

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        result = self.env.step(action)
        self._write()
        return result

    def _write(self) -> None:
        frame = self.env.render()
        if self._writer is None or not isinstance(frame, np.ndarray):
            raise RuntimeError("VideoWriter writes frames of an open rgb_array env only")
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        """Finish the video, move it to `path`, close the env."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            os.replace(self._part, self.path)
        super().close()

    def discard(self) -> None:
        """Stop writing and delete the partial video (`path` is not touched), then close the env."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            self._part.unlink(missing_ok=True)
        super().close()
