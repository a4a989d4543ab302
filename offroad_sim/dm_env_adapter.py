"""OffroadNav behind the dm_env API, for dm_control / Acme style agents (needs `pip install dm-env`).

    from offroad_sim.dm_env_adapter import OffroadNavDmEnv
    env = OffroadNavDmEnv(terrain="grass", seed=0)
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(agent(timestep.observation))

Mapping from the Gymnasium env: reset() -> FIRST (reward and discount None); a step -> MID with discount
1; termination (goal, rollover, off map, divergence) -> LAST with discount 0; truncation at the time
limit -> LAST with discount 1 (the state still has value). `step` after LAST, or on a fresh env, resets
(dm_env's contract) and ignores the action. The last step's Gymnasium info dict is `env.last_info`.
"""

from __future__ import annotations

from typing import Any

import dm_env
import numpy as np
from dm_env import specs

from offroad_sim.env import OffroadNavEnv


class OffroadNavDmEnv(dm_env.Environment):
    """A dm_env.Environment over a fresh OffroadNavEnv.

    Args:
        seed: seed of the first reset (later resets continue its random stream); None draws one.
        **env_kwargs: passed to OffroadNavEnv (terrain, friction, config, encoder, terrain_cache_dir).
    """

    def __init__(self, seed: int | None = None, **env_kwargs: Any) -> None:
        self.gym_env = OffroadNavEnv(**env_kwargs)
        self._seed = seed
        self._needs_reset = True
        self.last_info: dict[str, Any] = {}
        space = self.gym_env.observation_space
        self._observation_spec = specs.BoundedArray(
            space.shape, space.dtype, space.low, space.high, "observation"
        )
        action = self.gym_env.action_space
        self._action_spec = specs.BoundedArray(action.shape, action.dtype, action.low, action.high, "action")

    def reset(self) -> dm_env.TimeStep:
        """Start an episode: a FIRST time step."""
        obs, self.last_info = self.gym_env.reset(seed=self._seed)
        self._seed = None
        self._needs_reset = False
        return dm_env.restart(obs)

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        """Apply `action` (shape (2,), in [-1, 1]) for one 0.1 s control step."""
        if self._needs_reset:
            return self.reset()
        obs, reward, terminated, truncated, self.last_info = self.gym_env.step(action)
        if terminated:
            self._needs_reset = True
            return dm_env.termination(reward, obs)
        if truncated:
            self._needs_reset = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def observation_spec(self) -> specs.BoundedArray:
        """float32 (18,): terrain code, heading error / pi, speed / v_max (see OffroadNavEnv)."""
        return self._observation_spec

    def action_spec(self) -> specs.BoundedArray:
        """float32 (2,) in [-1, 1]: steering, target speed."""
        return self._action_spec

    def close(self) -> None:
        self.gym_env.close()
