"""Record OffroadNav episodes (and CARoL adaptation progress) for the Rerun viewer.

    with EpisodeRecorder("runs/eval.rrd") as recorder:
        result = record_episode(env, policy, seed=0, recorder=recorder, label="seed0")

Entities (all in metres, degrees, m/s; timelines `step` (control steps since reset, 0 = the reset pose)
and `sim_time` (seconds since reset), both restarting at every episode):

    /terrain/<kind>-<seed>-<key>        Mesh3D, static, logged once per terrain geometry
    /terrain/<...>/friction/<key>       Points3D, static, once per friction map: its cells on the ground,
                                        tinted blue by low friction (terrains.friction.friction_tint)
    /episodes/<label>/start, goal       Points3D (and the goal circle), static
    /episodes/<label>/vehicle           Transform3D per step; body and wheels below it, static
    /episodes/<label>/trajectory        LineStrips3D, static, logged once at the end, coloured by outcome
    /episodes/<label>/camera            EncodedImage (JPEG) per step, the env's rendered frame (`frames=True`)
    /plots/<quantity>/<label>           Scalars per step: roll, pitch, speed, heading_error, reward
    /events                             TextLog: episode starts and outcomes, adaptation notes
    /adaptation/...                     similarity weights, per-iteration metrics, the comparison table

rerun is imported inside the functions that need it, never at module import. A step's data is buffered
and sent column-wise when the episode ends, which keeps recording cheap; frames are sent as they come.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, SupportsFloat

import numpy as np

from offroad_sim import constants as C
from offroad_sim.display import has_display
from offroad_sim.episodes import EpisodeResult, Policy, run_episode
from terrains.friction import friction_at, friction_tint
from terrains.mesh import terrain_mesh
from terrains.spec import TerrainSpec

if TYPE_CHECKING:
    import gymnasium as gym
    import rerun.blueprint as rrb

    from offroad_sim.env import OffroadNavEnv

APPLICATION_ID = "offroad_sim"
DEFAULT_RECORDING_DIR = Path("runs") / "rerun"
"""Where `--rerun spawn` saves its recording when no display exists."""
MESH_CELL = 0.2
"""Grid spacing of the logged terrain mesh, metres: the 0.05 m heightfield decimated 4 x 4 (10k vertices,
about 0.5 MB per terrain; boulders stay, pebbles go)."""
FRICTION_POINT_SPACING = 0.25
"""Spacing of the friction map's points on the ground, metres (6400 points on a 20 m map)."""
FRICTION_POINT_RGB = (235, 225, 200)
"""Colour of a friction-map point of high friction, before the tint (RGB)."""
JPEG_QUALITY = 80
"""Quality of the logged camera frames (about 11 kB per 640 x 480 frame)."""

PLOTS: dict[str, str] = {
    "roll": "roll (deg)",
    "pitch": "pitch (deg)",
    "speed": "speed (m/s)",
    "heading_error": "heading error (deg)",
    "reward": "reward",
}
"""Time-series quantity -> view title."""
OUTCOME_COLORS: dict[str, tuple[int, int, int]] = {
    "success": (40, 200, 80),
    "timeout": (240, 200, 40),
    "rollover": (230, 50, 40),
    "off_map": (240, 120, 30),
    "diverged": (200, 40, 200),
    "interrupted": (150, 150, 150),
}
"""Trajectory colour per episode outcome (RGB)."""
OUTCOME_LEVELS: dict[str, str] = {"success": "INFO", "timeout": "WARN", "interrupted": "WARN"}
"""TextLog level per outcome; any other outcome (rollover, off_map, diverged) is an ERROR."""


def rerun_quaternion(wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo's (w, x, y, z) quaternion(s), shape (..., 4), in Rerun's (x, y, z, w) order."""
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def offroad_episode(env: gym.Env) -> tuple[OffroadNavEnv, TerrainSpec]:
    """The OffroadNavEnv inside `env` (wrappers removed) and its episode's terrain; TypeError for another env,
    RuntimeError before its first reset."""
    from offroad_sim.env import OffroadNavEnv

    base = env.unwrapped
    if not isinstance(base, OffroadNavEnv):
        raise TypeError(f"recording needs an OffroadNavEnv, got {type(base).__name__}")
    if base.terrain_spec is None:
        raise RuntimeError("call env.reset() before recording the episode")
    return base, base.terrain_spec


def default_recording_path(name: str) -> Path:
    """runs/rerun/<name>-<local time>.rrd."""
    return DEFAULT_RECORDING_DIR / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}.rrd"


def entity_name(label: str) -> str:
    """`label` reduced to characters safe in an entity path component."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_") or "episode"


@dataclass(frozen=True)
class EpisodeView:
    """What the blueprint needs of one recorded episode: its entities and the initial camera (metres)."""

    root: str
    terrain: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    frames: bool = False
    friction: str | None = None
    """The entity of the episode's friction map (None without a map)."""


CHASE_CAMERA = (3.0, 2.5)
"""Initial eye of an episode's 3D view: this far behind the start (away from the goal) and this far above
it, in metres, looking at the midpoint between start and goal."""


@dataclass
class _Episode:
    """The buffered steps of the episode being recorded."""

    label: str
    steps: list[int] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)
    quaternions: list[np.ndarray] = field(default_factory=list)
    scalars: dict[str, list[float]] = field(default_factory=lambda: {name: [] for name in PLOTS})
    episode_return: float = 0.0


class EpisodeRecorder:
    """Writes episodes to one Rerun recording (a .rrd file or a spawned viewer).

    Args:
        target: path of a .rrd file, or "spawn" to open a viewer; without a display "spawn" saves to
            `default_recording_path(name)` and prints a warning.
        name: recording name shown in the viewer (and used in the default file name).
        mesh_cell: grid spacing of the logged terrain mesh, metres (decimates the heightfield).
        frames: also log the env's rendered frame (`env.render()`, render_mode "rgb_array") at every step,
            shown beside the episode's 3D view.

    Use as a context manager (or call `close()`): the file's footer is written on close.
    """

    def __init__(
        self,
        target: str | os.PathLike[str],
        name: str = APPLICATION_ID,
        mesh_cell: float = MESH_CELL,
        frames: bool = False,
    ) -> None:
        import rerun as rr

        if not (math.isfinite(mesh_cell) and mesh_cell > 0):
            raise ValueError(f"mesh_cell must be a finite positive number (metres), got {mesh_cell}")
        self._rr = rr
        self.mesh_cell = mesh_cell
        self.frames = frames
        self.rec = rr.RecordingStream(APPLICATION_ID)
        self.path: Path | None = None
        if str(target) == C.RERUN_SPAWN and has_display():
            self.rec.spawn()
        else:
            if str(target) == C.RERUN_SPAWN:
                self.path = default_recording_path(name)
                print(
                    f"warning: no display found; saving the recording to {self.path} instead "
                    f"(open it with `rerun {self.path}`)",
                    file=sys.stderr,
                )
            else:
                self.path = Path(target)
                if self.path.suffix != ".rrd":
                    raise ValueError(f"a Rerun recording path must end in .rrd, got {self.path}")
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.rec.save(self.path)
        self.rec.send_recording_name(name)
        self._terrains: set[str] = set()
        self._views: list[EpisodeView] = []  # in recording order
        self._metrics: list[str] = []
        self._adaptation = False
        self._episode: _Episode | None = None
        self._closed = False

    # ------------------------------------------------------------------------------------------ episodes
    def start_episode(self, env: gym.Env, label: str) -> None:
        """Log the terrain (first time only), start and goal markers and the vehicle body, right after
        `env.reset()`; the reset pose becomes step 0."""
        rr = self._rr
        if self._episode is not None:
            raise RuntimeError(f"episode {self._episode.label!r} is still open; call end_episode first")
        env, spec = offroad_episode(env)
        if self.frames and env.render_mode != "rgb_array":
            raise ValueError(f"frames=True needs an env with render_mode='rgb_array', got {env.render_mode!r}")
        label = self._unique(entity_name(label))
        root = f"/episodes/{label}"
        terrain = self._log_terrain(spec, env._sampler.heights)
        ground = env._sampler.height
        friction = self._log_friction_map(spec, ground, terrain)
        start = env.vehicle.position
        goal = np.array([env.goal[0], env.goal[1], float(ground(env.goal[0], env.goal[1]))])
        start_ground = np.array([start[0], start[1], float(ground(start[0], start[1]))])
        self.rec.log(
            f"{root}/start",
            rr.Points3D([start_ground + [0, 0, 0.05]], radii=0.12, colors=(60, 120, 255), labels="start"),
            static=True,
        )
        self.rec.log(
            f"{root}/goal",
            rr.Points3D([goal + [0, 0, 0.05]], radii=0.12, colors=(40, 200, 80), labels="goal"),
            static=True,
        )
        angle = np.linspace(0, 2 * np.pi, 49)
        r = env.config.goal_radius
        circle = np.stack(
            [
                goal[0] + r * np.cos(angle),
                goal[1] + r * np.sin(angle),
                ground(goal[0] + r * np.cos(angle), goal[1] + r * np.sin(angle)) + 0.03,
            ],
            axis=1,
        )
        self.rec.log(f"{root}/goal/radius", rr.LineStrips3D([circle], radii=0.015, colors=(40, 200, 80)), static=True)
        self._log_vehicle_body(env, f"{root}/vehicle")

        back, up = CHASE_CAMERA
        direction = (goal - start_ground) / max(float(np.linalg.norm(goal - start_ground)), 1e-9)
        eye = start_ground - back * direction + [0.0, 0.0, up]
        middle = tuple(((start_ground + goal) / 2).tolist())
        self._views.append(EpisodeView(root, terrain, tuple(eye.tolist()), middle, self.frames, friction))
        self._layout_changed()
        self._episode = _Episode(label)
        self._append(env, 0, 0.0)
        self._event(
            0,
            0.0,
            "INFO",
            f"{label}: start on {spec.kind} seed {spec.seed}, friction {spec.friction:.2f}"
            f"{' (the mean of its friction map)' if spec.friction_map else ''}, "
            f"goal {math.dist(start[:2], goal[:2]):.1f} m away",
        )

    def log_step(self, env: gym.Env, reward: SupportsFloat, info: Mapping[str, Any]) -> None:
        """Buffer one control step: the vehicle pose and the plotted quantities from `info`."""
        episode = self._require_episode()
        self._append(offroad_episode(env)[0], len(episode.steps), float(info["sim_time"]))
        for name, value in (
            ("roll", info["roll"]),
            ("pitch", info["pitch"]),
            ("speed", info["speed"]),
            ("heading_error", math.degrees(info["heading_error"])),
            ("reward", reward),
        ):
            episode.scalars[name].append(float(value))
        episode.episode_return += float(reward)

    def end_episode(self, outcome: str) -> None:
        """Send the episode's buffered steps, its trajectory coloured by `outcome` and the outcome event."""
        rr = self._rr
        episode = self._require_episode()
        self._episode = None
        root = f"/episodes/{episode.label}"
        steps, times = np.array(episode.steps), np.array(episode.times)
        positions = np.array(episode.positions, dtype=np.float32)
        self.rec.send_columns(
            f"{root}/vehicle",
            indexes=self._indexes(steps, times),
            columns=rr.Transform3D.columns(
                translation=positions, quaternion=rerun_quaternion(np.array(episode.quaternions))
            ),
        )
        for name, values in episode.scalars.items():
            if values:
                path = f"/plots/{name}/{episode.label}"
                self.rec.log(path, rr.SeriesLines(names=episode.label), static=True)
                self.rec.send_columns(
                    path,
                    indexes=self._indexes(steps[1:], times[1:]),
                    columns=rr.Scalars.columns(scalars=np.array(values)),
                )
        self.rec.log(
            f"{root}/trajectory",
            rr.LineStrips3D([positions], radii=0.025, colors=OUTCOME_COLORS.get(outcome, (150, 150, 150))),
            static=True,
        )
        self._event(
            int(steps[-1]),
            float(times[-1]),
            OUTCOME_LEVELS.get(outcome, "ERROR"),
            f"{episode.label}: {outcome} after {steps[-1]} steps ({times[-1]:.1f} s), "
            f"return {episode.episode_return:.2f}",
        )

    # ------------------------------------------------------------------------------------------ adaptation
    def log_weights(self, names: Sequence[str], weights: Sequence[float] | np.ndarray, iteration: int = 0) -> None:
        """The similarity weight of each source at adaptation `iteration`: a bar chart (sources in the
        order of `names`), one time series per source and a log line naming them."""
        rr = self._rr
        weights = np.asarray(weights, dtype=np.float64)
        if weights.shape != (len(names),):
            raise ValueError(f"got {weights.shape} weights for {len(names)} source names")
        self.rec.set_time("iteration", sequence=iteration)
        self.rec.log("/adaptation/weights", rr.BarChart(weights))
        for name, weight in zip(names, weights, strict=True):
            self.rec.log(f"/adaptation/weight/{entity_name(name)}", rr.Scalars(weight))
        self.rec.log(
            "/events",
            rr.TextLog(
                f"iteration {iteration} similarity weights: "
                + ", ".join(f"{n}={w:.3f}" for n, w in zip(names, weights, strict=True)),
                level="INFO",
            ),
        )
        self.rec.reset_time()
        self._adaptation = True
        self._layout_changed()

    def log_iteration(self, iteration: int, metrics: Mapping[str, float]) -> None:
        """Per-iteration adaptation metrics (e.g. success_rate, mean_return), one time series each on the
        `iteration` timeline."""
        rr = self._rr
        self.rec.set_time("iteration", sequence=iteration)
        for key, value in metrics.items():
            self.rec.log(f"/adaptation/metrics/{entity_name(key)}", rr.Scalars(float(value)))
        self.rec.reset_time()
        new = [entity_name(k) for k in metrics if entity_name(k) not in self._metrics]
        self._metrics += new
        self._adaptation = True
        if new:
            self._layout_changed()

    def log_table(self, markdown: str) -> None:
        """The final comparison table (markdown), shown as a text document."""
        self.rec.log(
            "/adaptation/table",
            self._rr.TextDocument(markdown, media_type=self._rr.MediaType.MARKDOWN),
            static=True,
        )
        self._adaptation = True
        self._layout_changed()

    # ------------------------------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """End an open episode as 'interrupted', send the final blueprint and write the file's footer."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._episode is not None and self._episode.steps:
                self.end_episode("interrupted")
            self._send_blueprint()
        finally:
            self.rec.flush()
            self.rec.disconnect()

    def __enter__(self) -> EpisodeRecorder:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    # ------------------------------------------------------------------------------------------ helpers
    def _require_episode(self) -> _Episode:
        if self._episode is None:
            raise RuntimeError("no episode is open; call start_episode(env, label) after env.reset()")
        return self._episode

    def _unique(self, label: str) -> str:
        taken = {view.root.rsplit("/", 1)[1] for view in self._views}
        candidate, n = label, 1
        while candidate in taken:
            n += 1
            candidate = f"{label}-{n}"
        return candidate

    def _append(self, env: OffroadNavEnv, step: int, sim_time: float) -> None:
        episode = self._require_episode()
        episode.steps.append(step)
        episode.times.append(sim_time)
        episode.positions.append(env.vehicle.position)
        episode.quaternions.append(env.vehicle.quaternion)
        if self.frames:  # sent now: a frame is too large to buffer for a whole episode
            self.rec.set_time("step", sequence=step)
            self.rec.set_time("sim_time", duration=sim_time)
            frame = self._rr.Image(env.render()).compress(jpeg_quality=JPEG_QUALITY)
            self.rec.log(f"/episodes/{episode.label}/camera", frame)
            self.rec.reset_time()

    def _indexes(self, steps: np.ndarray, times: np.ndarray) -> list[Any]:
        rr = self._rr
        return [rr.TimeColumn("step", sequence=steps), rr.TimeColumn("sim_time", duration=times)]

    def _event(self, step: int, sim_time: float, level: str, text: str) -> None:
        self.rec.set_time("step", sequence=step)
        self.rec.set_time("sim_time", duration=sim_time)
        self.rec.log("/events", self._rr.TextLog(text, level=level))
        self.rec.reset_time()

    def _log_terrain(self, spec: TerrainSpec, heights: np.ndarray) -> str:
        """Log the mesh of terrain `spec` (elevations `heights`, metres) once per geometry, decimated to about
        `mesh_cell`; returns its entity path."""
        rr = self._rr
        terrain = f"/terrain/{spec.kind}-{spec.seed}-{spec.geometry_key()[:8]}"
        if terrain not in self._terrains:
            mesh = terrain_mesh(spec, heights, stride=max(1, round(self.mesh_cell / spec.cell_size)))
            self.rec.log(
                terrain,
                rr.Mesh3D(
                    vertex_positions=mesh.vertices.astype(np.float32),
                    triangle_indices=mesh.faces.astype(np.uint32),
                    vertex_normals=mesh.normals.astype(np.float32),
                    vertex_colors=mesh.colors,
                ),
                static=True,
            )
            self._terrains.add(terrain)
        return terrain

    def _log_friction_map(
        self, spec: TerrainSpec, ground: Callable[[np.ndarray, np.ndarray], np.ndarray], terrain: str
    ) -> str | None:
        """Log the friction map of `spec` under `terrain` (once per map) as points every FRICTION_POINT_SPACING
        metres on the ground (`ground`: elevation at x, y, metres), tinted by friction; returns its entity
        path, or None when `spec` has no map."""
        grid = spec.friction_grid()
        if grid is None:
            return None
        path = f"{terrain}/friction/{hashlib.sha256(grid.tobytes()).hexdigest()[:8]}"
        if path not in self._terrains:
            x = np.arange(-spec.size_x / 2, spec.size_x / 2 + 1e-9, FRICTION_POINT_SPACING)
            y = np.arange(-spec.size_y / 2, spec.size_y / 2 + 1e-9, FRICTION_POINT_SPACING)
            xx, yy = (a.ravel() for a in np.meshgrid(x, y))
            mu = friction_at(grid, spec.size_x, spec.size_y, xx, yy)
            points = np.stack([xx, yy, ground(xx, yy) + 0.03], axis=1).astype(np.float32)
            colors = friction_tint(np.array(FRICTION_POINT_RGB), mu).round().astype(np.uint8)
            self.rec.log(path, self._rr.Points3D(points, radii=0.05, colors=colors), static=True)
            self._terrains.add(path)
        return path

    def _log_vehicle_body(self, env: OffroadNavEnv, path: str) -> None:
        """Chassis and roof boxes and the four wheels, in the chassis frame, from the compiled model."""
        rr, model = self._rr, env.model
        boxes = [model.geom(name) for name in (C.CHASSIS_GEOM, C.ROOF_GEOM)]
        self.rec.log(
            f"{path}/body",
            rr.Boxes3D(
                centers=[g.pos for g in boxes],
                half_sizes=[g.size for g in boxes],
                colors=[(np.asarray(g.rgba[:3]) * 255).astype(np.uint8) for g in boxes],
                fill_mode="solid",
            ),
            static=True,
        )
        knuckles = [model.body(name).pos for name in C.KNUCKLE_BODIES]
        radius = C.WHEEL_RADIUS
        self.rec.log(
            f"{path}/wheels",
            rr.Ellipsoids3D(
                centers=knuckles,
                half_sizes=[[radius, radius * 0.6, radius]] * len(knuckles),
                colors=(25, 25, 25),
                fill_mode="solid",
            ),
            static=True,
        )

    def _layout_changed(self) -> None:
        """Resend the blueprint to a live viewer; a file gets its blueprint once, on close (each send
        stores the whole layout again)."""
        if self.path is None:
            self._send_blueprint()

    def _send_blueprint(self) -> None:
        self.rec.send_blueprint(default_blueprint(self._views, self._metrics, self._adaptation))


def default_blueprint(views: Sequence[EpisodeView], metrics: Sequence[str] = (), adaptation: bool = False):
    """The layout a recording opens with: a 3D tab per episode (its terrain and friction map, markers, car and
    trajectory, the camera behind the start looking along the path and following the car; beside it the frames
    when they were logged; an adaptation tab when adaptation data exists) beside the time series and the
    event log; time paused at step 0.

    Args:
        views: the recorded episodes, in tab order.
        metrics: adaptation metric names logged with `log_iteration`.
        adaptation: whether any adaptation data was logged.
    """
    import rerun.blueprint as rrb

    tabs: list[rrb.Container | rrb.View] = []
    for v in views:
        name = v.root.rsplit("/", 1)[1]
        ground = [f"{v.terrain}/**"] if v.friction is None else [v.terrain, v.friction]
        scene = rrb.Spatial3DView(
            name=name,
            origin="/",
            contents=[*ground, f"{v.root}/**"] + ([f"- {v.root}/camera"] if v.frames else []),
            eye_controls=rrb.EyeControls3D(position=v.eye, look_target=v.target, tracking_entity=f"{v.root}/vehicle"),
        )
        camera = rrb.Spatial2DView(name=f"{name} camera", origin=f"{v.root}/camera")
        tabs.append(rrb.Horizontal(scene, camera, column_shares=[3, 2], name=name) if v.frames else scene)
    if adaptation:
        tabs.append(
            rrb.Vertical(
                rrb.BarChartView(name="similarity weights", origin="/adaptation/weights"),
                rrb.TimeSeriesView(name="weight per source", origin="/adaptation/weight"),
                *[rrb.TimeSeriesView(name=m, origin=f"/adaptation/metrics/{m}") for m in metrics],
                rrb.TextDocumentView(name="comparison", origin="/adaptation/table"),
                name="adaptation",
            )
        )
    plots = [rrb.TimeSeriesView(name=title, origin=f"/plots/{name}") for name, title in PLOTS.items()]
    side = rrb.Vertical(*plots, rrb.TextLogView(name="events", origin="/events"), row_shares=[1] * len(plots) + [1.5])
    main = rrb.Tabs(*tabs, name="episodes") if tabs else rrb.Spatial3DView(origin="/")
    return rrb.Blueprint(
        rrb.Horizontal(main, side, column_shares=[3, 2]),
        rrb.TimePanel(state="collapsed", timeline="step", play_state="paused"),
        collapse_panels=True,
    )


class _RecordedEnv:
    """Passes `reset` and `step` to an env and records them (the interface `run_episode` uses)."""

    def __init__(self, env: gym.Env, recorder: EpisodeRecorder, label: str) -> None:
        self.env, self.recorder, self.label = env, recorder, label

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self.recorder.start_episode(self.env, self.label)
        return obs, info

    def step(self, action: np.ndarray):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.recorder.log_step(self.env, reward, info)
        return obs, reward, terminated, truncated, info


def record_episode(
    env: gym.Env, act: Policy, seed: int, recorder: EpisodeRecorder, label: str | None = None
) -> EpisodeResult:
    """`run_episode(env, act, seed)` recorded into `recorder` under `label` (default 'seed<seed>')."""
    result = run_episode(_RecordedEnv(env, recorder, label or f"seed{seed}"), act, seed)
    recorder.end_episode(result.outcome)
    return result
