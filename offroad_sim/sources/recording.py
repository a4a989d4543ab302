"""Context trials on OffroadNav recorded as a Minari dataset: the same episodes the adaptation's context step
drives (`offroad_sim.adaptation.context.measure_context`: reset seeds seeds.context_seeds of run `seed`, the
context explorer seeded by `seed`), so `python -m carol weights` on the dataset gives the weights that
`python -m offroad_sim.context weights` computes on the same trials.

Each Minari episode holds T + 1 observations, T actions, rewards, terminations, truncations and per-step infos
with the true friction (``infos["friction"]``, T + 1 values: the reset's and each step's). A step whose
physics diverged is not recorded (as `collect_episodes` drops it); the episode then ends truncated there, and
an episode with no recorded step is left out. The dataset's metadata carry the observation layout
(``observation_layout``: name -> [start, stop) indices into the observation) and the recording's settings
(``context``: terrain, friction, trials, seed, explorer).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from offroad_sim import seeds
from offroad_sim.env import OffroadNavEnv
from offroad_sim.observation import STRUCTURE
from offroad_sim.sources.context_data import collect_episodes, context_explorer

__all__ = ["EpisodeRecorder", "observation_layout", "record_context_dataset"]

Policy = Callable[[np.ndarray], np.ndarray]


@dataclass
class _Episode:
    """One episode's columns as Minari's EpisodeBuffer takes them."""

    observations: list[np.ndarray]
    friction: list[float]
    actions: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    terminations: list[bool] = field(default_factory=list)
    truncations: list[bool] = field(default_factory=list)


class EpisodeRecorder(gym.Wrapper[np.ndarray, np.ndarray, np.ndarray, np.ndarray]):
    """Records every episode of an OffroadNavEnv (observations, actions, rewards, end flags, true friction),
    leaving out a step whose physics diverged and ending the episode there (truncated)."""

    def __init__(self, env: OffroadNavEnv) -> None:
        super().__init__(env)
        self.episodes: list[_Episode] = []

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.episodes.append(_Episode([np.array(obs, np.float32)], [self._friction()]))
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        episode = self.episodes[-1]
        if info["physics_diverged"]:
            if episode.truncations:
                episode.truncations[-1] = not episode.terminations[-1]
            return obs, reward, terminated, truncated, info
        episode.observations.append(np.array(obs, np.float32))
        episode.friction.append(self._friction())
        episode.actions.append(np.array(action, np.float32))
        episode.rewards.append(float(reward))
        episode.terminations.append(bool(terminated))
        episode.truncations.append(bool(truncated))
        return obs, reward, terminated, truncated, info

    def _friction(self) -> float:
        """The friction of the current terrain (the true value a context dataset is labelled with)."""
        return float(self.env.unwrapped.terrain_spec.friction)  # type: ignore[attr-defined]

    def buffers(self) -> list[Any]:
        """The recorded episodes with at least one step, as ``minari.data_collector.EpisodeBuffer`` objects."""
        from minari.data_collector import EpisodeBuffer

        kept = [e for e in self.episodes if e.actions]
        return [
            EpisodeBuffer(id=k, observations=np.stack(e.observations), actions=np.stack(e.actions),
                          rewards=e.rewards, terminations=e.terminations, truncations=e.truncations,
                          infos={"friction": list(e.friction)})
            for k, e in enumerate(kept)
        ]  # fmt: skip


def observation_layout() -> dict[str, list[int]]:
    """OffroadNav's observation fields as name -> [start, stop) (observation.STRUCTURE, JSON-ready)."""
    layout = {}
    for name, where in STRUCTURE.items():
        if isinstance(where, slice):
            layout[name] = [int(where.start), int(where.stop)]
        else:
            layout[name] = [int(where), int(where) + 1]
    return layout


def record_context_dataset(
    dataset_id: str,
    terrain: str,
    friction: float | None,
    trials: int,
    seed: int = 0,
    *,
    act: Policy | None = None,
    progress: bool = False,
) -> Any:
    """Drive `trials` context episodes on (terrain, friction) and write them as the Minari dataset `dataset_id`
    (arrow storage, under $MINARI_DATASETS_PATH); returns the ``minari.MinariDataset``.

    The episodes are those of `measure_context` with the same `seed`: reset seeds
    seeds.context_seeds(seed, trials), driven by `act` (default: context_explorer(seed), as
    `python -m offroad_sim.context weights` uses). ValueError when `dataset_id` is malformed (Minari's
    ``(namespace/)name-v<version>``, no dots) or exists already, or when no episode has a step."""
    import minari
    from minari.dataset.minari_dataset import parse_dataset_id

    parse_dataset_id(dataset_id)  # ValueError for a malformed id, before any episode is driven
    if dataset_id in minari.list_local_datasets():
        raise ValueError(f"a Minari dataset {dataset_id!r} exists already")
    env = EpisodeRecorder(OffroadNavEnv(terrain=terrain, friction=friction))
    policy = context_explorer(seed) if act is None else act
    reset_seeds = seeds.context_seeds(seed, trials)
    collect_episodes(env, policy, reset_seeds, "record", progress)
    buffers = env.buffers()
    if not buffers:
        raise ValueError("no context episode has a step (the physics diverged at every start)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Minari's reminders of optional metadata
        dataset = minari.create_dataset_from_buffers(
            dataset_id, buffers, observation_space=env.observation_space, action_space=env.action_space,
            algorithm_name="context explorer (offroad_sim.driver.ManoeuvreDriver)" if act is None else "given policy",
            author="offroad_sim", description=f"OffroadNav context trials on {terrain} at friction {friction}",
            data_format="arrow",
        )  # fmt: skip
    context = {"terrain": terrain, "friction": friction, "trials": trials, "seed": seed,
               "explorer": "manoeuvres" if act is None else "given"}  # fmt: skip
    dataset.storage.update_metadata({"observation_layout": observation_layout(), "context": context})
    return dataset
