"""OffroadNav: drive a 1/10-scale 4WD car from a start to a goal across a procedural terrain."""

from __future__ import annotations

import functools
import math
from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np

from offroad_sim import constants as C
from offroad_sim import observation, rewards
from offroad_sim.config import OffroadNavConfig
from offroad_sim.display import has_display
from offroad_sim.footprint import HeightmapSampler, sample_offsets
from offroad_sim.readout import observe_kinematics, read_step, state_valid
from offroad_sim.render import CAMERAS, FrameRenderer, add_goal_disc
from offroad_sim.scene import Scene, WheelFriction, build_model, paint_friction, set_friction, set_heights
from offroad_sim.terrain_code import TerrainEncoder, load_shipped_encoder
from offroad_sim.terrain_code.base import encode_into
from offroad_sim.vehicle import Kinematics, Vehicle
from terrains import GENERATORS, HeightmapCache, TerrainPreset, TerrainSpec, generate, get_preset

_BADQPOS, _BADQVEL, _BADQACC = (int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                                   mujoco.mjtWarning.mjWARN_BADQACC))  # fmt: skip
REWARD_TERMS = ("progress", "tilt", "goal", "rollover", "off_map", "timeout", "diverged")

SETTLE_SHIFT_MARGIN = 0.5
"""A reset whose settle phase moves the car horizontally farther from its drop point than gravity alone
could (g t^2 / 2 for a car released at rest, t = settle_time) plus this margin has diverged, metres: 1.73 m
at the default 0.5 s, against at most 0.25 m measured at frictions in [MIN_FRICTION, MAX_FRICTION]
(docs/soak.md)."""
SETTLE_MAX_DEPTH = 0.1
"""A reset that ends with the chassis centre this far below the terrain under it has diverged (the car
went through the heightfield), metres."""


class _Pose(NamedTuple):
    """The car's state as the task sees it: its kinematics and where the goal lies (metres, radians)."""

    car: Kinematics
    distance: float
    heading_error: float


@functools.cache
def _square_grid(radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) offsets, metres, of a 5 x 5 grid spanning [-radius, radius] on both axes (25 points each)."""
    offsets = np.linspace(-radius, radius, 5)
    dx, dy = np.meshgrid(offsets, offsets)
    return dx.ravel(), dy.ravel()


def wrap_angle(angle: float) -> float:
    """`angle` (radians) wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


class OffroadNavEnv(gym.Env):
    """Off-road point-to-point navigation on a MuJoCo heightfield.

    ## Action Space
    `Box(-1, 1, (2,), float32)`: action[0] steering (+1 = full left, MAX_STEER = 0.5 rad of the virtual
    centre wheel, split Ackermann-style between the front wheels); action[1] target speed, mapped linearly
    from [-1, 1] to [v_min, v_max] = [-0.5, 2.0] m/s and tracked by torque-limited wheel speed servos.
    Non-finite actions raise ValueError; finite ones are clipped to [-1, 1].

    ## Observation Space
    `Box(float32, (23,))`, see `observation_structure` and offroad_sim.observation:
    obs[0:16] terrain code in [-1, 1] of the 32 x 32 footprint (0.1 m spacing, 0.8 m behind to 2.3 m
    ahead, heading-aligned; see offroad_sim.footprint) from the terrain encoder (the shipped SWAE);
    obs[16] heading error / pi in [-1, 1] (angle from the car's heading to the goal direction, positive =
    goal on the left);
    obs[17] forward speed / v_max, clipped to [-2, 2];
    obs[18] sideways speed / v_max, clipped to [-2, 2] (body y, positive left);
    obs[19] yaw rate / 4 rad/s, clipped to [-2, 2];
    obs[20], obs[21] sin(roll), sin(pitch);
    obs[22] wheel slip: (mean wheel rim speed - forward speed) / v_max, clipped to [-2, 2].
    obs[17:23] is the car's proprioception (gyro, velocimeter, orientation, wheel encoders): what CARoL's
    context models predict (offroad_sim.sources.context_data).

    ## Rewards
    reward = sum over terms of scale * term (scales in `OffroadNavConfig.rewards`), each reported as
    `info["reward_<term>"]`: progress (metres gained toward the goal), tilt (radians of |roll| and
    |pitch| beyond 4 degrees, rewards.TILT_LIMIT), goal, rollover, off_map, timeout, diverged (1 on the
    step they happen). No term pays for time (as in the paper); the discount alone prefers shorter paths.

    ## Starting State
    Per episode: friction drawn from the preset's range (fixed presets: constant), or a friction map drawn
    from its layout (the `ridge-*` and `rock-patches` presets, see Friction Map); the start and goal of
    the terrain kind's route where it has one and the map holds it `map_margin` from the edge (`ridge` and
    `rock`: (-6, 0) to (6, 0), across the ridge, on maps of at least 14 m), otherwise a start on
    level-enough ground at least `map_margin` from the edge and a goal 6-10 m away;
    a heading within +-120 degrees of the goal direction; the car dropped onto the terrain and settled for
    0.5 s. A new terrain geometry (seed drawn from the preset's pool) every `terrain_resample_every`
    episodes and on every seeded reset.

    ## Episode End
    Terminated on success (within `goal_radius` = 0.5 m of the goal), rollover (|roll| or |pitch| > 70
    degrees), leaving the map, or physics divergence; truncated at `time_limit` = 30 s (300 steps); the env
    owns this limit because it pays the timeout term.

    ## Physics Divergence
    A step has diverged when MuJoCo's BADQPOS, BADQVEL or BADQACC warning counter grows during its physics
    (MuJoCo has then reset the state to the model's default pose), or the state ends non-finite, or the
    chassis falls below the heightfield's solid base. A reset has diverged when the same happens while the
    car settles, or the settled car is off the map (the step's off-map test), more than
    `SETTLE_MAX_DEPTH` = 0.1 m below the terrain under it, or farther from its drop point than gravity alone
    could move it plus `SETTLE_SHIFT_MARGIN` (1.73 m at the default settle_time). A diverged reset returns
    `info["physics_diverged"]` = True and the observation of the intended drop pose (start, heading, at
    rest); a diverged step returns the last valid observation. In both cases the env never simulates the
    broken state: every later step, until the next reset, returns that same observation with
    terminated=True, `info["physics_diverged"]` = True and the diverged reward term. Neither happens for
    valid inputs (benchmarks/soak.py, docs/soak.md); the other MuJoCo warnings (INERTIA, CONTACTFULL,
    CNSTRFULL, BADCTRL) are counted there too and never fire either.

    ## Friction Map
    A terrain with a friction map (`TerrainSpec.friction_map`) gives each wheel the friction of the map cell
    under it: after the reset's drop, after the settle and after every step's physics, each wheel geom's
    friction becomes the map's value at the wheel's centre, and holds through the next step's physics (the
    map changes cells every 0.1 m or more; the car covers at most 0.2 m per step; docs/friction_map.md).
    `info["friction_under_wheels"]` is the mean of the four (without a map: `info["friction"]`); the
    observation never holds it. With a map, `info["friction"]` is the map's mean, what every other part of
    the car feels on the ground. Frames tint low friction blue.

    ## Rendering
    `render_mode="rgb_array"`: `render()` returns a uint8 (height, width, 3) RGB frame, 480 x 640 by default,
    from `camera` ("chase": behind and above the car, turning with it; "top": 3.5 m above it, looking down,
    north up; "overview": behind and above the car, the goal in view), with the goal drawn as a yellow disc of
    `goal_radius` and a red pole. Offscreen through MuJoCo's OpenGL renderer (offroad_sim.render: EGL or
    OSMesa without a display, chosen when the first frame is made; RenderError when none works). `"human"`
    (offered only where a display exists) opens MuJoCo's passive viewer and refreshes it after every reset
    and step. Without a render mode nothing is rendered or allocated. `metadata["render_fps"]` is the control
    rate, so Gymnasium's RecordVideo plays in real time.

    ## Arguments
    terrain: preset name (terrains.PRESETS: "concrete", "grass", "rock", "ridge-concrete-grass", ...) or a
    full TerrainSpec (fixed geometry).
    friction: overrides the friction of every episode, everywhere (a preset's friction map is dropped;
    dimensionless, in [MIN_FRICTION, MAX_FRICTION] = [0.05, 2], `terrains.spec`).
    config: OffroadNavConfig. encoder: TerrainEncoder (default: the shipped SWAE, policies/swae/).
    terrain_cache_dir: optional folder for an on-disk heightmap cache.
    render_mode: None, "rgb_array" or (with a display) "human". camera: "chase", "top" or "overview".
    width, height: frame size in pixels.
    scene: builds the MJCF model for the terrain layout (default `offroad_sim.scene.compose`); a function
    that edits what `compose` returns adds obstacles, sensors or cameras, or attaches another vehicle.
    """

    metadata = {"render_modes": ["rgb_array", "human"] if has_display() else ["rgb_array"], "render_fps": 10}
    observation_structure = observation.STRUCTURE
    _DATA_VIEWS = ("_qpos", "_qvel", "_sensordata", "_warning_counts", "_geom_xpos", "_geom_friction")
    """The attributes `_bind_data_views` sets."""

    def __init__(
        self,
        terrain: str | TerrainSpec = "grass",
        friction: float | None = None,
        config: OffroadNavConfig | None = None,
        encoder: TerrainEncoder | None = None,
        terrain_cache_dir: str | None = None,
        render_mode: str | None = None,
        camera: str = "chase",
        width: int = 640,
        height: int = 480,
        scene: Scene | None = None,
    ) -> None:
        self._set_rendering(render_mode, camera, width, height)
        self.config = config or OffroadNavConfig()
        scales = self.config.rewards
        self._reward_scales = tuple((name, f"reward_{name}", getattr(scales, name)) for name in REWARD_TERMS)
        """(term, info key, scale) of every reward term, in REWARD_TERMS order."""
        self.metadata = {**self.metadata, "render_fps": self.config.control_hz}
        self._terrain = terrain if isinstance(terrain, TerrainSpec) else get_preset(terrain)
        """What the episodes draw from: a preset (geometry and friction) or one fixed TerrainSpec."""
        self.preset = self._terrain if isinstance(self._terrain, TerrainPreset) else None
        layout = self._terrain if isinstance(self._terrain, TerrainSpec) else self._terrain.spec(self._terrain.seeds[0])
        if friction is not None:
            layout = layout.replace(friction=float(friction))  # validates the range
        self.friction_override = friction
        self.encoder = encoder or load_shipped_encoder()
        self._cache = HeightmapCache(terrain_cache_dir) if terrain_cache_dir else None

        flat = np.zeros(layout.shape, dtype=np.float32)
        self.model = build_model(layout, flat, scene)
        self.data = mujoco.MjData(self.model)
        self.vehicle = Vehicle(self.model, self.data)
        self._bind_data_views()
        self.n_substeps = round(1.0 / (self.config.control_hz * self.model.opt.timestep))
        self.half_extent = (layout.size_x / 2, layout.size_y / 2)

        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        high = np.ones(observation.OBS_DIM, dtype=np.float32)
        for index, bound in observation.BOUNDS.items():
            high[index] = bound
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float32)

        self._init_episode_state(HeightmapSampler(flat, layout.cell_size))

    def _set_rendering(self, render_mode: str | None, camera: str, width: int, height: int) -> None:
        """Check and keep the rendering arguments (see the class docstring, Rendering); nothing is allocated."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            needs = " (human needs a display)" if render_mode == "human" else ""
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None{needs}, "
                             f"got {render_mode!r}")  # fmt: skip
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; choose one of: {', '.join(CAMERAS)}")
        if not (width >= 1 and height >= 1):
            raise ValueError(f"frame size must be positive, got {width} x {height}")
        self.render_mode, self.camera, self.width, self.height = render_mode, camera, int(width), int(height)
        self._renderer: FrameRenderer | None = None
        self._viewer: Any = None

    def _init_episode_state(self, ground: HeightmapSampler) -> None:
        """The per-episode state before the first reset (on the `ground` the model was built with), and the
        buffers every step rewrites."""
        self.terrain_spec: TerrainSpec | None = None
        self._sampler = ground
        """Elevation lookup of the ground the model holds."""
        self._wheel_friction: WheelFriction | None = None
        """The episode's friction map applied to the wheels; None without a map."""
        self._under_wheels = 0.0
        """Mean friction of the four wheels, as last written (dimensionless)."""
        self._painted: TerrainSpec | None = None
        """The terrain whose friction the ground texture shows."""
        self._episodes_on_terrain = 0
        self.goal = np.zeros(2)
        self._goal_x = self._goal_y = 0.0
        """`goal` as Python floats (read every step)."""
        footprint = self.encoder.layout
        self._footprint_offsets = sample_offsets(footprint)
        self._patch = np.empty((1, footprint.rows * footprint.cols), dtype=np.float32)
        """The observation's footprint, rewritten every step."""
        self._kinematics = np.empty(len(Kinematics._fields))
        """The car's `Kinematics` fields as `read_step` writes them, rewritten every step."""
        self._proprioception = np.array(observation.PROPRIOCEPTION)
        self._root_z = self.vehicle.root_qpos + 2
        """Address of the chassis height in `data.qpos`."""
        self._distance = 0.0
        self._steps = 0
        self._last_obs: np.ndarray | None = None
        self._last_pose: _Pose | None = None
        self._diverged = False
        """True from a diverged reset or step until the next reset: step() then never simulates."""
        self._warnings_before = 0
        """MuJoCo's divergence warning count when the current step's physics started (`begin_step`)."""

    # ----------------------------------------------------------------------------------------- terrain
    def _heights(self, spec: TerrainSpec) -> np.ndarray:
        return self._cache.get(spec) if self._cache else generate(spec)

    def _draw_terrain(self, new_geometry: bool) -> None:
        """Choose this episode's terrain: the geometry (regenerated only when it changes) and the friction.

        A preset draws both (`TerrainPreset.sample_spec`: the geometry seed, then the friction) or, keeping the
        last geometry, the friction alone (`TerrainPreset.draw_friction`: a friction, or a friction map); a
        TerrainSpec keeps its own. The `friction` argument then replaces the drawn friction (and map), so it
        changes nothing else of the episode."""
        source, previous = self._terrain, self.terrain_spec
        if isinstance(source, TerrainSpec):
            spec, same_map = source, previous is not None
        elif new_geometry or previous is None:
            spec = source.sample_spec(self.np_random)
            same_map = previous is not None and spec.geometry_key() == previous.geometry_key()
        else:  # the last episode's map, not hashed again
            spec, same_map = source.draw_friction(self.np_random, previous), True
        if self.friction_override is not None:
            spec = spec.replace(friction=float(self.friction_override), friction_map=())
        if not same_map:
            heights = self._heights(spec)
            set_heights(self.model, spec, heights)
            self._sampler = HeightmapSampler(heights, spec.cell_size)
        set_friction(self.model, spec.friction)
        self._wheel_friction = WheelFriction(self.model, spec) if spec.friction_map else None
        self._under_wheels = spec.friction
        self.terrain_spec = spec

    def _apply_friction_map(self) -> None:
        """Give each wheel the friction of the map cell under it (`WheelFriction`), if the terrain has a map."""
        if self._wheel_friction is not None:
            self._under_wheels = self._wheel_friction.apply(self._geom_xpos, self._geom_friction)

    def _draw_start_goal(self, spec: TerrainSpec) -> tuple[np.ndarray, np.ndarray]:
        rng, cfg = self.np_random, self.config
        if cfg.start_goal_pairs:
            x0, y0, xg, yg = cfg.start_goal_pairs[int(rng.integers(len(cfg.start_goal_pairs)))]
            return np.array([x0, y0]), np.array([xg, yg])
        limit = np.array(self.half_extent) - cfg.map_margin
        route = GENERATORS[spec.kind].route
        if route is not None and np.all(np.abs(route) <= np.tile(limit, 2)):
            return np.array(route[:2]), np.array(route[2:])
        for _ in range(100):
            start = rng.uniform(-limit, limit)
            angle = rng.uniform(-math.pi, math.pi)
            goal = start + rng.uniform(*cfg.goal_distance) * np.array([math.cos(angle), math.sin(angle)])
            if np.all(np.abs(goal) <= limit) and self._is_level(start):
                return start, goal
        return start, goal  # a rough start after 100 tries is still a valid episode

    def _is_level(self, xy: np.ndarray, radius: float = 0.35, max_range: float = 0.08) -> bool:
        """True when the ground within `radius` metres varies by less than `max_range` metres."""
        h = self._ground_around(xy, radius)
        return float(h.max() - h.min()) < max_range

    def _ground_around(self, xy: np.ndarray, radius: float) -> np.ndarray:
        """Elevations (metres) at the 5 x 5 points of a square grid of half-width `radius` metres centred on `xy`."""
        dx, dy = _square_grid(radius)
        return self._sampler.height(xy[0] + dx, xy[1] + dy)

    # ----------------------------------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        new_geometry = seed is not None or self._episodes_on_terrain >= self.config.terrain_resample_every
        self._draw_terrain(new_geometry)
        spec = self._episode_spec()
        self._episodes_on_terrain = 1 if new_geometry else self._episodes_on_terrain + 1

        start, self.goal = self._draw_start_goal(spec)
        self._goal_x, self._goal_y = float(self.goal[0]), float(self.goal[1])
        to_goal = math.atan2(*(self.goal - start)[::-1])
        heading = to_goal + float(self.np_random.uniform(-1, 1)) * self.config.start_heading_spread
        mujoco.mj_resetData(self.model, self.data)
        ground = float(self._ground_around(start, 0.3).max())
        drop_z = ground + C.WHEEL_RADIUS + 0.07
        self.vehicle.place(start[0], start[1], drop_z, heading)
        self.vehicle.apply(0.0, 0.0)
        if self._wheel_friction is not None:
            mujoco.mj_kinematics(self.model, self.data)  # the wheels' positions at the drop pose
            self._apply_friction_map()
        mujoco.mj_step(self.model, self.data, nstep=round(self.config.settle_time / self.model.opt.timestep))
        self.data.time = 0.0

        self._steps = 0
        # mj_resetData zeroed the warning counters: any count now was raised while settling
        obs = np.empty(observation.OBS_DIM, dtype=np.float32)
        settled = not (self._divergence_warnings() > 0 or self._settle_failed(start))
        pose = self._read_observation(obs) if settled else None
        self._diverged = pose is None
        if pose is None:  # report the drop pose, never the state MuJoCo reset to or the car flung away
            level_at_rest = Kinematics(float(start[0]), float(start[1]), drop_z, 0.0, 0.0, wrap_angle(heading),
                                       0.0, 0.0, 0.0, 0.0)  # fmt: skip
            pose = self._observe(level_at_rest, obs)
        else:
            self._apply_friction_map()
        self._distance = pose.distance
        self._last_obs, self._last_pose = obs, pose
        if self.render_mode == "human":
            self.render()
        return obs, self._info(pose, spec, diverged=self._diverged)

    def step(self, action):
        if not self.begin_step(action):
            mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        result = self.end_step()
        if self.render_mode == "human":
            self.render()
        return result

    def begin_step(self, action) -> bool:
        """The first half of `step`: check `action` and write the controls; True when this episode has
        diverged, so the physics must not run. The physics then runs (`n_substeps` mj_steps) and `end_step`
        finishes; front ends that step the physics themselves (offroad_sim.dm_control_env) call the halves."""
        if type(action) is np.ndarray and action.shape == (2,) and action.dtype.kind == "f":  # no array conversion
            steer, throttle = (float(value) for value in action.tolist())  # Python floats: cheaper than numpy
        else:
            action = np.asarray(action, dtype=np.float64)
            if action.shape != (2,):
                raise ValueError(f"action must have shape (2,), got {action.shape}")
            steer, throttle = float(action[0]), float(action[1])
        if not (math.isfinite(steer) and math.isfinite(throttle)):
            raise ValueError(f"action must be finite, got {action.tolist()}")
        steer, throttle = min(1.0, max(-1.0, steer)), min(1.0, max(-1.0, throttle))
        if self._diverged:  # a diverged reset or step: never simulate the state MuJoCo reset to
            return True
        cfg = self.config
        speed = cfg.v_min + (throttle + 1.0) / 2.0 * (cfg.v_max - cfg.v_min)
        self.vehicle.apply(steer * C.MAX_STEER, speed)
        self._warnings_before = self._divergence_warnings()
        return False

    def end_step(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The second half of `step`, after the physics: (obs, reward, terminated, truncated, info)."""
        cfg = self.config
        obs = np.empty(observation.OBS_DIM, dtype=np.float32)
        pose = None
        if not (self._diverged or self._divergence_warnings() > self._warnings_before):
            pose = self._read_observation(obs)  # None when the state is broken
        diverged = self._diverged = pose is None
        if not diverged:
            self._apply_friction_map()
        self._steps += 1

        terms = dict.fromkeys(REWARD_TERMS, 0.0)
        truncated = self._steps >= cfg.max_episode_steps
        if pose is None:  # MuJoCo has reset the state: report the last valid one
            (obs, pose), terminated, success = self._last_state(), True, False
            terms["diverged"] = 1.0
        else:
            x, y, roll, pitch = pose.car.x, pose.car.y, pose.car.roll, pose.car.pitch
            distance = pose.distance
            success = distance < cfg.goal_radius
            rolled = max(abs(roll), abs(pitch)) > cfg.rollover_limit
            off_map = (
                abs(x) > self.half_extent[0] - cfg.off_map_margin or abs(y) > self.half_extent[1] - cfg.off_map_margin
            )
            terminated = bool(success or rolled or off_map)
            terms.update(
                progress=rewards.progress(self._distance, distance),
                tilt=rewards.tilt(roll, pitch),
                goal=rewards.indicator(success),
                rollover=rewards.indicator(rolled),
                off_map=rewards.indicator(off_map),
            )
            self._distance = distance
        truncated = bool(truncated and not terminated)
        terms["timeout"] = rewards.indicator(truncated)

        info = self._info(pose, self._episode_spec(), diverged=diverged, success=success)
        reward = 0.0
        for name, key, scale in self._reward_scales:
            info[key] = weighted = scale * terms[name]
            reward += weighted
        self._last_obs, self._last_pose = obs, pose
        return obs, reward, terminated, truncated, info

    @property
    def renderer(self) -> FrameRenderer | None:
        """The offscreen renderer ("rgb_array"), made by the first `render()`; None before."""
        return self._renderer

    def render(self) -> np.ndarray | None:
        """The frame of the current state from `camera` ("rgb_array"), or None after refreshing the viewer
        ("human") or without a render mode (see the class docstring, Rendering)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to the env")
            return None
        spec, texture = self.terrain_spec, None
        goal = [*self.goal.tolist(), float(self._sampler.height(*self.goal))] if spec is not None else None
        if spec is not None and self._painted is not spec:  # a new terrain: its friction tint
            texture, self._painted = paint_friction(self.model, spec), spec
        if self.render_mode == "human":
            self._show(goal, texture)
            return None
        if self._renderer is None:
            self._renderer = FrameRenderer(self.model, self.width, self.height)
        return self._renderer.render(self.data, self.camera, goal, self.config.goal_radius)

    def _show(self, goal: list[float] | None, texture: int | None = None) -> None:
        """Refresh MuJoCo's passive viewer (opened on the first call) on the current state, from `camera`,
        with the goal disc; `texture`: the id of a texture repainted since the last refresh."""
        if self._viewer is None:
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.model, self.data)
            with self._viewer.lock():  # the window starts on `camera`; the user may move it
                if self.camera in C.CAMERAS:  # overview: the viewer's own free camera
                    self._viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
                    self._viewer.cam.fixedcamid = self.model.camera(C.CAMERAS[self.camera]).id
        elif texture is not None:
            self._viewer.update_texture(texture)
        with self._viewer.lock():
            self._viewer.user_scn.ngeom = 0
            if goal is not None:
                add_goal_disc(self._viewer.user_scn, goal, self.config.goal_radius)
        self._viewer.sync()

    def close(self) -> None:
        """Free the renderer and close the viewer, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the OpenGL renderer or the viewer (a copy makes its own on its first frame) and without
        the views of `data` (a copy binds its own)."""
        views = dict.fromkeys(self._DATA_VIEWS)
        return {**self.__dict__, **views, "_renderer": None, "_viewer": None}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickle, then bind the views of the new `data`."""
        self.__dict__.update(state)
        self._bind_data_views()

    def _bind_data_views(self) -> None:
        """Keep views of the `data` (and `model`) arrays that every step reads or writes (`_DATA_VIEWS`):
        MuJoCo's bindings build a new numpy view on each attribute access, 0.1-0.7 us apiece."""
        data = self.data
        self._qpos, self._qvel, self._sensordata = data.qpos, data.qvel, data.sensordata
        self._warning_counts = data.warning.number
        self._geom_xpos, self._geom_friction = data.geom_xpos, self.model.geom_friction

    # ----------------------------------------------------------------------------------------- helpers
    def _divergence_warnings(self) -> int:
        """Sum of MuJoCo's BADQPOS, BADQVEL and BADQACC counters (each one means MuJoCo reset the state)."""
        warnings = self._warning_counts.tolist()
        return warnings[_BADQPOS] + warnings[_BADQVEL] + warnings[_BADQACC]

    def _state_broken(self) -> bool:
        """True when the state is non-finite or the chassis is below the heightfield's solid base."""
        return not state_valid(self._qpos, self._qvel, self._root_z, C.TERRAIN_BASE_DEPTH)

    def _settle_failed(self, start: np.ndarray) -> bool:
        """True when the settled car is broken, off the map, below the terrain or far from its drop point
        (see the class docstring, Physics Divergence)."""
        if self._state_broken():
            return True
        adr = self.vehicle.root_qpos
        x, y, z = (float(v) for v in self.data.qpos[adr : adr + 3])
        margin = self.config.off_map_margin
        if abs(x) > self.half_extent[0] - margin or abs(y) > self.half_extent[1] - margin:
            return True
        if z < float(self._sampler.height(np.array(x), np.array(y))) - SETTLE_MAX_DEPTH:
            return True
        free_fall = 0.5 * abs(float(self.model.opt.gravity[2])) * self.config.settle_time**2
        return math.hypot(x - start[0], y - start[1]) > free_fall + SETTLE_SHIFT_MARGIN

    def _pose_of(self, car: Kinematics) -> _Pose:
        """The task's view of a car in state `car`: its distance to the goal and the goal's bearing."""
        dx, dy = self._goal_x - car.x, self._goal_y - car.y
        return _Pose(car, math.hypot(dx, dy), wrap_angle(math.atan2(dy, dx) - car.heading))

    def _read_observation(self, obs: np.ndarray) -> _Pose | None:
        """Read the simulation's state into `obs` (one compiled `read_step`, then the terrain code) and
        return its pose; None, with `obs` unwritten, when the state is broken (see `_state_broken`)."""
        sampler, (fwd, lat) = self._sampler, self._footprint_offsets
        valid = read_step(self._sensordata, self._qpos, self._qvel, self._root_z, C.TERRAIN_BASE_DEPTH,
                          self.vehicle.kinematics_at, C.WHEEL_RADIUS, sampler.flat, sampler.grid, fwd, lat,
                          self.config.v_max, observation.YAW_RATE_SCALE, self._proprioception, self._kinematics,
                          self._patch, obs)  # fmt: skip
        if not valid:
            return None
        pose = self._pose_of(Kinematics._make(self._kinematics.tolist()))
        self._finish_observation(pose, obs)
        return pose

    def _observe(self, car: Kinematics, obs: np.ndarray) -> _Pose:
        """Write into `obs` the observation of a car in state `car` (not the simulation's) and return its pose."""
        sampler, (fwd, lat) = self._sampler, self._footprint_offsets
        self._kinematics[:] = car
        observe_kinematics(self._kinematics, sampler.flat, sampler.grid, fwd, lat, self.config.v_max,
                           observation.YAW_RATE_SCALE, self._proprioception, self._patch, obs)  # fmt: skip
        pose = self._pose_of(car)
        self._finish_observation(pose, obs)
        return pose

    def _finish_observation(self, pose: _Pose, obs: np.ndarray) -> None:
        """The entries of `obs` that `read_step` leaves: the heading error, then the footprint's terrain code."""
        obs[observation.HEADING_ERROR] = pose.heading_error / math.pi
        encode_into(self.encoder, self._patch, obs[None, observation.TERRAIN_CODE])

    def _episode_spec(self) -> TerrainSpec:
        """This episode's terrain (drawn by `reset`); gymnasium's ResetNeeded before the first reset."""
        if self.terrain_spec is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        return self.terrain_spec

    def _last_state(self) -> tuple[np.ndarray, _Pose]:
        """The last valid observation and pose; gymnasium's ResetNeeded before the first reset."""
        if self._last_obs is None or self._last_pose is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        return self._last_obs, self._last_pose

    def _info(self, pose: _Pose, spec: TerrainSpec, diverged: bool, success: bool = False) -> dict[str, Any]:
        return {
            "is_success": bool(success),
            "roll": math.degrees(pose.car.roll),
            "pitch": math.degrees(pose.car.pitch),
            "distance_to_goal": self._distance,
            "friction": spec.friction,
            "friction_under_wheels": self._under_wheels,
            "terrain_kind": spec.kind,
            "terrain_seed": spec.seed,
            "physics_diverged": bool(diverged),
            "speed": pose.car.speed,
            "heading": pose.car.heading,
            "heading_error": pose.heading_error,
            "position": np.array([pose.car.x, pose.car.y, pose.car.z]),
            "goal": self.goal.copy(),
            "sim_time": self._steps / self.config.control_hz,
        }
