"""OffroadNav as a dm_control environment, in the suite's style: `load` returns a `control.Environment`.

    from offroad_sim.dm_control_env import load
    env = load("rock", random=0)                     # terrain preset (or TerrainSpec), friction, first reset's seed
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(agent(timestep.observation))
    env.physics.named.data.sensordata["car/gyro"]   # the physics, through dm_control's named indexing

    # where a display exists, the dm_control viewer:
    python -c "from dm_control import viewer; from offroad_sim.dm_control_env import load; viewer.launch(load)"

One task, two front ends. The Task runs the Gymnasium env's own task logic (`OffroadNavEnv.reset`,
`begin_step`, `end_step`) on the env's compiled model and MjData, and `control.Environment` steps that physics
in between with the same `mj_step` call (`legacy_step=False`). So, for the same reset seed and actions, the
rewards, terminations and task observations equal OffroadNavEnv's bit for bit
(tests/offroad_sim/test_dm_control_env.py).

Observations (named, an OrderedDict; see `OffroadNavTask.observation_spec`):
    terrain_code (16,) float32, heading_error () float32 (/ pi), speed, lateral_speed () float32 (/ v_max),
        yaw_rate () float32 (/ 4 rad/s), roll, pitch () float32 (sines), wheel_slip () float32 (/ v_max): the
        Gymnasium observation's entries (offroad_sim.observation), so its policies act on them unchanged;
    velocity (3,): the chassis velocity in its own frame (velocimeter, m/s); gyro (3,): its angular velocity
        (rad/s); joint_velocities (10,): suspension (m/s), steering and wheel joints (rad/s), in model order.
A diverged episode repeats the last valid proprioception (zeros after a diverged reset, the car at rest).

Time steps: reset -> FIRST; a step -> MID (discount 1); termination (goal, rollover, off map, divergence) ->
LAST with discount 0; truncation at the time limit -> LAST with discount 1. `step` after LAST, or on a fresh
environment, resets (dm_env's contract). The Gymnasium info dict of the last reset or step is
`env.task.last_info`. MuJoCo warnings never raise PhysicsError here: the task reports divergence by the env's
rules (`info["physics_diverged"]`, the diverged reward term), and dm_control logs the warning. Frames:
`env.physics.render(...)` is dm_control's (headless: set MUJOCO_GL=egl before importing anything); the
Gymnasium env renders with offroad_sim.render.
"""

from __future__ import annotations

import collections
from typing import Any

import gymnasium as gym
import numpy as np
from dm_control import mjcf
from dm_control.mujoco.wrapper import core
from dm_control.rl import control
from dm_env import specs

from offroad_sim import constants as C
from offroad_sim import observation
from offroad_sim.env import OffroadNavEnv
from terrains import TerrainSpec

PROPRIOCEPTION = ("velocity", "gyro", "joint_velocities")


class Physics(mjcf.Physics):
    """dm_control physics of the composed model, with the car's readings by name (body frame, SI units).

    `frozen` (set by the task after a divergence) makes `step` a no-op: the state MuJoCo reset to is never
    simulated, as in OffroadNavEnv.step."""

    frozen: bool = False

    def velocity(self) -> np.ndarray:
        """Chassis linear velocity in the chassis frame, m/s (x forward)."""
        return self.named.data.sensordata[C.SENSORS["velocimeter"]].copy()

    def gyro(self) -> np.ndarray:
        """Chassis angular velocity in the chassis frame, rad/s."""
        return self.named.data.sensordata[C.SENSORS["gyro"]].copy()

    def joint_velocities(self) -> np.ndarray:
        """Velocities of every joint but the free one: suspension (m/s), steering and wheels (rad/s)."""
        return self.data.qvel[self.model.jnt_dofadr[1] :].copy()  # the free joint's 6 dofs come first

    def step(self, nstep: int = 1) -> None:
        """Advance `nstep` physics steps; MuJoCo warnings are logged, not raised (the task handles divergence)."""
        if self.frozen:
            return
        with self.suppress_physics_errors():
            super().step(nstep)


class OffroadNavTask(control.Task):
    """The OffroadNav task on `env` (an OffroadNavEnv whose MjData the Physics wraps).

    Args:
        env: the Gymnasium env holding the task state (terrain, goal, reward terms).
        random: seed of the first reset (later resets continue its random stream); None draws one.
    """

    def __init__(self, env: OffroadNavEnv, random: int | None = None) -> None:
        self.env = env
        self._seed = random
        self.last_info: dict[str, Any] = {}
        self._obs = np.zeros(observation.OBS_DIM, dtype=np.float32)
        self._result: tuple[np.ndarray, float, bool, bool, dict[str, Any]] | None = None
        self._proprioception: dict[str, np.ndarray] | None = None

    def initialize_episode(self, physics: Physics) -> None:
        """Reset the env: terrain, friction, start and goal, the car dropped and settled (OffroadNavEnv.reset)."""
        physics.frozen = False
        self._obs, self.last_info = self.env.reset(seed=self._seed)
        self._seed = None
        self._result = None
        self._proprioception = None

    def before_step(self, action: np.ndarray, physics: Physics) -> None:
        """Check the action and write the controls (OffroadNavEnv.begin_step); after a divergence the physics
        stays frozen until the next episode."""
        physics.frozen = self.env.begin_step(action)

    def after_step(self, physics: Physics) -> None:
        """Compute reward, termination and observation (OffroadNavEnv.end_step)."""
        self._result = self.env.end_step()
        self._obs, self.last_info = self._result[0], self._result[4]

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """float32 (2,) in [-1, 1]: steering (+1 = full left), target speed (-1..1 -> -0.5..2 m/s)."""
        space = _box(self.env.action_space)
        return specs.BoundedArray(space.shape, space.dtype, space.low, space.high, name="action")

    def observation_spec(self, physics: Physics) -> collections.OrderedDict[str, specs.Array]:
        """The named observations (module docstring): bounded task entries, unbounded proprioception."""
        space = _box(self.env.observation_space)
        low, high = space.low, space.high
        spec: collections.OrderedDict[str, specs.Array] = collections.OrderedDict(
            (name, specs.BoundedArray(low[index].shape, np.float32, low[index], high[index], name=name))
            for name, index in observation.STRUCTURE.items()
        )
        for name in PROPRIOCEPTION:
            spec[name] = specs.Array(getattr(physics, name)().shape, np.float64, name=name)
        return spec

    def get_observation(self, physics: Physics) -> collections.OrderedDict[str, np.ndarray]:
        """The task entries of the env's observation, and the proprioception read from `physics` by name."""
        obs = collections.OrderedDict(
            (name, np.array(self._obs[index], dtype=np.float32)) for name, index in observation.STRUCTURE.items()
        )
        if not self.last_info.get("physics_diverged", False):
            self._proprioception = {name: getattr(physics, name)() for name in PROPRIOCEPTION}
        elif self._proprioception is None:  # a diverged reset: the drop pose, at rest
            self._proprioception = {name: np.zeros_like(getattr(physics, name)()) for name in PROPRIOCEPTION}
        obs.update(self._proprioception)
        return obs

    def get_reward(self, physics: Physics) -> float:
        """The Gymnasium env's reward for the step (sum of the terms in `last_info["reward_<term>"]`)."""
        return self._last_step()[1]

    def get_termination(self, physics: Physics) -> float | None:
        """0 on termination (goal, rollover, off map, divergence), 1 on truncation, None otherwise."""
        _, _, terminated, truncated, _ = self._last_step()
        return 0.0 if terminated else 1.0 if truncated else None

    def _last_step(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The env's (obs, reward, terminated, truncated, info) of the last step; RuntimeError before one."""
        if self._result is None:
            raise RuntimeError("OffroadNavTask: no step since the episode began")
        return self._result


def _box(space: gym.Space[Any]) -> gym.spaces.Box:
    """`space` as the Box it is (OffroadNavEnv's spaces are Boxes); TypeError otherwise."""
    if not isinstance(space, gym.spaces.Box):
        raise TypeError(f"expected a Box space, got {space}")
    return space


def load(
    terrain: str | TerrainSpec = "grass",
    friction: float | None = None,
    random: int | None = None,
    environment_kwargs: dict[str, Any] | None = None,
    **env_kwargs: Any,
) -> control.Environment:
    """The OffroadNav dm_control environment on `terrain` (a preset name or a TerrainSpec).

    Args:
        terrain, friction: as for OffroadNavEnv (friction overrides every episode's, dimensionless).
        random: seed of the first reset; None draws one.
        environment_kwargs: passed to control.Environment (e.g. flat_observation=True).
        **env_kwargs: passed to OffroadNavEnv (config, encoder, terrain_cache_dir, scene).
    """
    env = OffroadNavEnv(terrain=terrain, friction=friction, **env_kwargs)
    physics = Physics(core.MjData(env.data))
    task = OffroadNavTask(env, random=random)
    return control.Environment(physics, task, n_sub_steps=env.n_substeps, legacy_step=False,
                               **(environment_kwargs or {}))  # fmt: skip
