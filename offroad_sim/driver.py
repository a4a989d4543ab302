"""A scripted pure-pursuit driver: the stand-in for the paper's manual driving."""

from __future__ import annotations

import math

import numpy as np

from offroad_sim import constants as C
from offroad_sim.observation import HEADING_ERROR


class ScriptedDriver:
    """Pure pursuit toward the goal, computed from the observation alone.

    The goal direction comes from obs[16] (heading error / pi). Pure pursuit with lookahead L steers
    along an arc of curvature 2 sin(alpha) / L through the lookahead point; the steering angle is
    atan(wheelbase * curvature), normalised by MAX_STEER. The speed action is constant. Optional
    Gaussian noise (std in action units) is added to both actions, then they are clipped to [-1, 1].

    Args:
        speed: speed action in [-1, 1] (0.36 commands about 1.2 m/s with the default config).
        lookahead: pure-pursuit lookahead distance, metres.
        noise_std: standard deviation of the action noise (action units).
        seed: seed of the noise generator.
    """

    def __init__(
        self, speed: float = 0.36, lookahead: float = 1.0, noise_std: float = 0.0, seed: int | None = None
    ) -> None:
        if not -1.0 <= speed <= 1.0:
            raise ValueError(f"speed must be an action in [-1, 1], got {speed}")
        if lookahead <= 0 or noise_std < 0:
            raise ValueError("lookahead must be positive and noise_std non-negative")
        self.speed, self.lookahead, self.noise_std = speed, lookahead, noise_std
        self.rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action (float32, shape (2,)) for one observation."""
        alpha = float(obs[HEADING_ERROR]) * math.pi
        curvature = 2.0 * math.sin(alpha) / self.lookahead
        steer = math.atan(C.WHEELBASE * curvature) / C.MAX_STEER
        action = np.array([steer, self.speed])
        if self.noise_std > 0:
            action = action + self.rng.normal(0.0, self.noise_std, size=2)
        return np.clip(action, -1.0, 1.0).astype(np.float32)

    def predict(self, obs: np.ndarray, state=None, episode_start=None, deterministic: bool = True):
        """SB3-style `predict` so the driver plugs into code written for policies (batched or single)."""
        obs = np.asarray(obs)
        actions = np.stack([self.act(o) for o in obs]) if obs.ndim == 2 else self.act(obs)
        return actions, state


MANOEUVRES = ("cruise", "launch", "steer_step", "coast")
"""What `ManoeuvreDriver` does in turn: cruise (pure pursuit at full speed: it climbs what lies on the way),
launch (brake hard, then full throttle from low speed: grip decides how fast the car gets going and how much the
wheels spin), steer_step (full lock one way at full speed: grip decides the yaw rate and the slide), coast (a slow
pursuit)."""


class ManoeuvreDriver:
    """The context explorer: pure pursuit toward the goal interleaved with manoeuvres that excite friction.

    One explorer serves both sides of CARoL's context step, the sources' transition-model data and the
    target's context trials, so the models are scored on the behaviour they were fitted on. Manoeuvres follow
    each other at random (uniform over MANOEUVRES); each lasts `steps` env steps (launch: half braking, half
    full throttle). The steering of every manoeuvre but steer_step is the pure pursuit of ScriptedDriver, so
    the car keeps heading for the goal and drives at the terrain's ridge. Gaussian noise (`noise_std`, action
    units) is added; actions are clipped to [-1, 1]. Seeded: the same seed gives the same actions for the same
    observations. The schedule runs on across episodes (no reset is needed).

    Args:
        steps: env steps per manoeuvre (10 = 1 s at the default control rate).
        noise_std: standard deviation of the action noise.
        seed: seed of the schedule and the noise.
    """

    def __init__(self, steps: int = 10, noise_std: float = 0.1, seed: int | None = None) -> None:
        if steps < 2 or noise_std < 0:
            raise ValueError("steps must be >= 2 and noise_std non-negative")
        self.steps, self.noise_std = int(steps), float(noise_std)
        self.rng = np.random.default_rng(seed)
        self._pursuit = ScriptedDriver(speed=1.0)
        self._manoeuvre, self._left, self._side = "cruise", 0, 1.0

    @property
    def manoeuvre(self) -> str:
        """The manoeuvre of the last action."""
        return self._manoeuvre

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action (float32, shape (2,)) for one observation."""
        if self._left == 0:
            self._manoeuvre = MANOEUVRES[int(self.rng.integers(len(MANOEUVRES)))]
            self._side = 1.0 if self.rng.random() < 0.5 else -1.0
            self._left = self.steps
        self._left -= 1
        steer = float(self._pursuit.act(obs)[0])
        if self._manoeuvre == "launch":
            speed = -1.0 if self._left >= self.steps // 2 else 1.0
        elif self._manoeuvre == "steer_step":
            steer, speed = self._side, 1.0
        elif self._manoeuvre == "coast":
            speed = 0.0
        else:
            speed = 1.0
        action = np.array([steer, speed])
        if self.noise_std > 0:
            action = action + self.rng.normal(0.0, self.noise_std, size=2)
        return np.clip(action, -1.0, 1.0).astype(np.float32)
