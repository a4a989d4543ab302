"""Named physics getters and control mapping for the car (dm_control style: physics apart from the task)."""

from __future__ import annotations

import math
from typing import NamedTuple

import mujoco
import numba
import numpy as np

from offroad_sim import constants as C


class Kinematics(NamedTuple):
    """Everything the task reads of the car at one instant (one sensor read; see `Vehicle.kinematics`)."""

    x: float
    y: float
    z: float
    """Chassis centre, metres."""
    roll: float
    pitch: float
    heading: float
    """Intrinsic z-y-x angles, radians (`Vehicle.euler`)."""
    speed: float
    lateral_speed: float
    """Body-x and body-y velocity, m/s."""
    yaw_rate: float
    """Angular velocity about body z, rad/s."""
    wheel_rim_speed: float
    """Mean wheel spin rate x WHEEL_RADIUS, m/s."""


@numba.njit(nogil=True, cache=True)
def read_kinematics(sensors: np.ndarray, qvel: np.ndarray, at: np.ndarray, wheel_radius: float,
                    out: np.ndarray) -> None:  # fmt: skip
    """out = the `Kinematics` fields, in order, from `sensors` (sensordata) and `qvel`; at = (position,
    orientation, velocimeter, gyro z sensor addresses, then the four drive-wheel dof addresses); metres."""
    p, q, v, gyro_z = at[0], at[1], at[2], at[3]
    w, x, y, z = sensors[q], sensors[q + 1], sensors[q + 2], sensors[q + 3]
    out[0], out[1], out[2] = sensors[p], sensors[p + 1], sensors[p + 2]
    out[3] = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    out[4] = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    out[5] = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    out[6], out[7], out[8] = sensors[v], sensors[v + 1], sensors[gyro_z]
    rim = 0.0 + qvel[at[4]] + qvel[at[5]] + qvel[at[6]] + qvel[at[7]]  # the order of numpy's mean of four
    out[9] = rim / 4 * wheel_radius


class Vehicle:
    """Reads the car's sensors and writes its controls on a (model, data) pair.

    Angles are radians, distances metres, speeds m/s, in the world frame unless stated.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self._root_qpos = model.joint(C.ROOT_JOINT).qposadr[0]
        self._root_qvel = model.joint(C.ROOT_JOINT).dofadr[0]
        self._sensor = {
            short: slice(model.sensor(name).adr[0], model.sensor(name).adr[0] + model.sensor(name).dim[0])
            for short, name in C.SENSORS.items()
        }
        self._wheel_dofs = np.array([model.joint(name).dofadr[0] for name in C.DRIVE_JOINTS])
        self._actuators, self._geometry = _control_layout(model)
        start = {short: int(index.start) for short, index in self._sensor.items()}
        self.kinematics_at = np.array(
            [start["position"], start["orientation"], start["velocimeter"], start["gyro"] + 2, *self._wheel_dofs]
        )
        """What `read_kinematics` reads: the position, orientation, velocimeter and gyro z sensor addresses, then
        the drive-wheel dof addresses."""
        self._kinematics = np.empty(len(Kinematics._fields))

    @property
    def root_qpos(self) -> int:
        """Address of the chassis free joint in `data.qpos`: (x, y, z) then the quaternion (w, x, y, z)."""
        return int(self._root_qpos)

    def _read(self, name: str) -> np.ndarray:
        return self.data.sensordata[self._sensor[name]]

    @property
    def position(self) -> np.ndarray:
        """Chassis centre (x, y, z), metres."""
        return self._read("position").copy()

    @property
    def quaternion(self) -> np.ndarray:
        """Chassis orientation as a unit quaternion (w, x, y, z), MuJoCo order."""
        return self._read("orientation").copy()

    @property
    def speed(self) -> float:
        """Forward (body-x) speed, m/s; negative when reversing."""
        return float(self._read("velocimeter")[0])

    @property
    def lateral_speed(self) -> float:
        """Sideways (body-y) speed, m/s; positive sliding left."""
        return float(self._read("velocimeter")[1])

    @property
    def wheel_rim_speed(self) -> float:
        """Mean over the four wheels of spin rate x WHEEL_RADIUS, m/s (equals `speed` when no wheel slips)."""
        return self.kinematics().wheel_rim_speed

    @property
    def yaw_rate(self) -> float:
        """Angular velocity about the body z axis, rad/s (positive turning left)."""
        return float(self._read("gyro")[2])

    @property
    def acceleration(self) -> np.ndarray:
        """Accelerometer reading in the body frame, m/s^2 (includes gravity: +9.81 on z at rest)."""
        return self._read("accelerometer").copy()

    def euler(self) -> tuple[float, float, float]:
        """(roll, pitch, heading) in radians, intrinsic z-y-x: heading is the yaw about world z."""
        car = self.kinematics()
        return car.roll, car.pitch, car.heading

    def kinematics(self) -> Kinematics:
        """Position, orientation, body velocities and wheel rim speed in one read (`read_kinematics`, which the
        env's per-step `offroad_sim.readout.read_step` calls too)."""
        read_kinematics(self.data.sensordata, self.data.qvel, self.kinematics_at, C.WHEEL_RADIUS, self._kinematics)
        return Kinematics._make(self._kinematics.tolist())

    @property
    def roll(self) -> float:
        """Roll angle, radians (positive: left side up)."""
        return self.euler()[0]

    @property
    def pitch(self) -> float:
        """Pitch angle, radians (positive: nose down, the z-y-x convention)."""
        return self.euler()[1]

    @property
    def heading(self) -> float:
        """Yaw of the body x axis about world z, radians in (-pi, pi]."""
        return self.euler()[2]

    def place(self, x: float, y: float, z: float, heading: float) -> None:
        """Put the chassis at (x, y, z) with the given heading, level and at rest."""
        qpos = self.data.qpos
        qpos[self._root_qpos : self._root_qpos + 3] = (x, y, z)
        qpos[self._root_qpos + 3 : self._root_qpos + 7] = (math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2))
        self.data.qvel[self._root_qvel : self._root_qvel + 6] = 0.0

    def apply(self, steer: float, speed: float) -> None:
        """Command a steering angle of the virtual centre wheel (radians, positive left) and a target
        forward speed (m/s), both taken as float64; see `write_controls`."""
        write_controls(self.data.ctrl, self._actuators, self._geometry, float(steer), float(speed))


def _control_layout(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """What `write_controls` needs of the car: the actuator indices of the left and right steering, then the
    fl, fr, rl, rr drive; and (max_steer radians, wheelbase, track, wheel radius metres)."""
    actuators = np.array([model.actuator(name).id for name in (*C.STEER_ACTUATORS, *C.DRIVE_ACTUATORS)])
    return actuators, np.array([C.MAX_STEER, C.WHEELBASE, C.TRACK, C.WHEEL_RADIUS])


@numba.njit(nogil=True, cache=True)
def write_controls(ctrl: np.ndarray, actuators: np.ndarray, geometry: np.ndarray, steer: float, speed: float) -> None:
    """Write into `ctrl` the controls of a steering angle `steer` (radians, positive left, clipped to +-max_steer)
    of the virtual centre wheel and a target forward speed `speed` (m/s). `actuators`: the indices of the left
    and right steering, then the fl, fr, rl, rr drive actuators; `geometry`: (max_steer radians, wheelbase,
    track, wheel radius metres), an argument rather than globals so that a compiled cache never keeps an old value.

    Ackermann split: each front wheel steers toward the common turning centre; an electronic
    differential gives each side its speed about that centre, so wheels roll without scrubbing.
    """
    max_steer, wheelbase, track, wheel_radius = geometry[0], geometry[1], geometry[2], geometry[3]
    left_steer, right_steer, front_left, front_right, rear_left, rear_right = actuators
    steer = max(-max_steer, min(max_steer, steer))
    if abs(steer) < 1e-4:
        ctrl[left_steer] = ctrl[right_steer] = 0.0
        ctrl[front_left] = ctrl[front_right] = ctrl[rear_left] = ctrl[rear_right] = speed / wheel_radius
        return
    radius = wheelbase / math.tan(steer)  # signed: positive turns left
    half_track = track / 2
    ctrl[left_steer] = math.atan(wheelbase / (radius - half_track))
    ctrl[right_steer] = math.atan(wheelbase / (radius + half_track))
    left, right = speed * (1 - half_track / radius), speed * (1 + half_track / radius)
    ctrl[front_left] = ctrl[rear_left] = left / wheel_radius
    ctrl[front_right] = ctrl[rear_right] = right / wheel_radius
