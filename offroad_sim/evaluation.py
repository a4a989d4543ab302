"""Evaluate a policy on a terrain preset: the policy a name gives, seeded episodes, a JSON-ready summary.

    from offroad_sim.env import OffroadNavEnv
    from offroad_sim.evaluation import evaluate, load_policy, report

    env = OffroadNavEnv(terrain="rock")
    results = evaluate(env, load_policy("policies/grass", env), episodes=20)
    print(report(results, policy="policies/grass", terrain="rock")["success_rate"])

This is `python -m offroad_sim.evaluate` without its table; `view_episodes` is `python -m offroad_sim.view`
(the episodes through `evaluate`, with a video or a first frame).
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from carol import deterministic_action
from offroad_sim.episodes import EpisodeResult, Policy, run_episode, summarise
from offroad_sim.viz import MESH_CELL
from runkit.cli import check_input_dir, check_input_file
from runkit.errors import UsageError

if TYPE_CHECKING:
    import gymnasium as gym

    from offroad_sim.env import OffroadNavEnv
    from offroad_sim.viz import EpisodeRecorder

SCRIPTED = "scripted"
"""The policy name of the scripted pure-pursuit driver (offroad_sim.driver.ScriptedDriver, no noise)."""
ONLINE = "online:"
"""The policy prefix of CARoL online: 'online:policies/concrete,policies/grass'."""


def policy_path(policy: str) -> Path | None:
    """The model zip that `policy` names (a source folder holding model.zip, or a zip; None for SCRIPTED);
    UsageError when it is missing or not a zip."""
    if policy == SCRIPTED:
        return None
    path = Path(policy)
    if path.is_dir():
        check_input_dir(path, "--policy")
        path = path / "model.zip"
    if not path.exists():
        raise UsageError(
            f"cannot read policy {policy}: no such file {path} "
            f"(give a source folder with model.zip, a .zip, or '{SCRIPTED}')"
        )
    check_input_file(path, "--policy")
    if not zipfile.is_zipfile(path):
        raise UsageError(f"cannot read policy {policy}: {path} is not an SB3 zip")
    return path


def zip_policy(path: Path) -> tuple[str, tuple[int, ...], tuple[int, ...]] | None:
    """(algorithm, observation shape, action shape) an SB3 zip records, read without loading it (the
    algorithm is the SB3 module of its policy class: PPO and A2C share 'actor-critic'); None when the zip
    records none of it (PPO.load then says what is wrong)."""
    try:
        data = json.loads(zipfile.ZipFile(path).read("data"))
        package = data["policy_class"]["__module__"].split(".")[1]
        shapes = [tuple(int(n) for n in data[space]["_shape"]) for space in ("observation_space", "action_space")]
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, zipfile.BadZipFile):
        return None
    return ("actor-critic" if package == "common" else package.upper()), shapes[0], shapes[1]


def made_by(path: Path) -> str:
    """' (made by <module>)' from the model card beside the zip `path`, '' without one."""
    try:
        command = json.loads((path.parent / "model_card.json").read_text())["command"].split()
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return ""
    return f" (made by {command[2]})" if command[:2] == ["python", "-m"] and len(command) > 2 else ""


def check_policy_fits(path: Path, env: OffroadNavEnv) -> None:
    """UsageError naming what `env` expects and what the zip `path` holds, unless it is an actor-critic
    (PPO) policy with the env's observation and action shapes."""
    recorded = zip_policy(path)
    if recorded is None:
        return
    algorithm, obs, act = recorded
    wanted = (env.observation_space.shape, env.action_space.shape)
    if algorithm != "actor-critic" or (obs, act) != wanted:
        got = "a PPO (actor-critic)" if algorithm == "actor-critic" else f"a {algorithm}"
        raise UsageError(
            f"--policy {path}: expects a PPO policy for OffroadNav with observations {wanted[0]} and actions "
            f"{wanted[1]}; got {got} policy with observations {obs} and actions {act}{made_by(path)}"
        )


def load_policy(policy: str, env: OffroadNavEnv) -> Policy:
    """obs -> deterministic action for `policy` (see `policy_path`); UsageError if it cannot drive `env`."""
    path = policy_path(policy)
    if path is None:
        from offroad_sim.driver import ScriptedDriver

        return ScriptedDriver().act
    check_policy_fits(path, env)
    from stable_baselines3 import PPO

    try:
        model = PPO.load(path, device="cpu")
    except Exception as err:  # SB3 raises many types for a bad zip; report it in one line
        raise UsageError(f"cannot load policy {path}: {type(err).__name__}: {err}".splitlines()[0]) from None
    return deterministic_action(model)


def online_folders(policy: str) -> list[Path]:
    """The source folders of an ONLINE policy 'online:DIR,DIR' (UsageError without any)."""
    folders = [Path(p) for p in policy[len(ONLINE) :].split(",") if p]
    if not folders:
        raise UsageError(f"--policy {policy}: name the source folders, e.g. {ONLINE}policies/concrete,policies/grass")
    return folders


def env_and_policy(policy: str, terrain: str, friction: float | None = None, **env_kwargs: Any) -> tuple[Any, Policy]:
    """(the OffroadNavEnv of `terrain` and `friction`, the policy `policy` names on it): a `load_policy` name, or
    ONLINE + source folders: CARoL online, their mixture under online weights (temperature 0.1, half-life 10
    steps), whose env is wrapped to feed the weights. `env_kwargs` go to OffroadNavEnv (e.g. render_mode);
    UsageError when the policy cannot drive the env."""
    from offroad_sim.env import OffroadNavEnv

    env = OffroadNavEnv(terrain=terrain, friction=friction, **env_kwargs)
    if not policy.startswith(ONLINE):
        return env, load_policy(policy, env)
    from offroad_sim.online.policies import online_method
    from offroad_sim.sources.loading import load_sources

    folders: list[Path | tuple[Path, Path | None]] = list(online_folders(policy))
    return online_method(load_sources(folders), env, 0.1, 10.0)


def evaluate(
    env: gym.Env,
    act: Policy,
    episodes: int,
    seed_offset: int = 0,
    recorder: EpisodeRecorder | None = None,
    progress: bool = False,
) -> list[EpisodeResult]:
    """Run episodes i = 0..episodes-1 from env.reset(seed=seed_offset + i); with an
    offroad_sim.viz.EpisodeRecorder every episode is recorded (labelled 'seed<seed>')."""
    from tqdm import tqdm

    from offroad_sim.viz import record_episode

    seeds = range(seed_offset, seed_offset + episodes)
    bar = tqdm(seeds, desc="episodes", disable=not progress, file=sys.stderr)
    if recorder is None:
        return [run_episode(env, act, seed) for seed in bar]
    return [record_episode(env, act, seed, recorder) for seed in bar]


class Viewed(NamedTuple):
    """What `view_episodes` drove: the episodes, the video's frame count (0 without one), the recording file."""

    results: list[EpisodeResult]
    video_frames: int
    recording: Path | None


def view_episodes(
    env: OffroadNavEnv,
    act: Policy,
    episodes: int,
    seed_offset: int = 0,
    *,
    video: Path | None = None,
    frame: Path | None = None,
    rerun: str | None = None,
    name: str = "view",
    rerun_frames: bool = False,
    mesh_cell: float = MESH_CELL,
    progress: bool = False,
) -> Viewed:
    """`evaluate` with pictures, `python -m offroad_sim.view` from Python.

    With `frame`, the frame after env.reset(seed=seed_offset) (the car settled at its start) is first written
    as a PNG (`write_frame`); with `video`, every episode's frames go into one MP4 at the env's render_fps, real
    time (offroad_sim.render.VideoWriter; deleted again when the episodes fail); with `rerun` (a PATH.rrd or
    'spawn') the episodes are recorded for Rerun as `name`, `rerun_frames` adding the camera frames, the terrain
    meshed every `mesh_cell` metres. Pictures need render_mode "rgb_array" (EGL or OSMesa without a display);
    RenderError when the env cannot render."""
    from offroad_sim.render import VideoWriter
    from offroad_sim.viz import EpisodeRecorder

    if frame is not None:
        write_frame(env, seed_offset, frame)
    writer = VideoWriter(env, video) if video is not None else None
    recorder = EpisodeRecorder(rerun, name, mesh_cell, rerun_frames) if rerun else None
    try:
        with recorder or contextlib.nullcontext():
            results = evaluate(writer or env, act, episodes, seed_offset, recorder, progress)
    except BaseException:
        if writer is not None:
            writer.discard()
        raise
    if writer is not None:
        writer.close()
    return Viewed(results, 0 if writer is None else writer.frames, None if recorder is None else recorder.path)


def write_frame(env: gym.Env, seed: int, path: Path) -> None:
    """The env's frame right after env.reset(seed=seed), as a PNG at `path` (written atomically)."""
    import imageio.v3 as iio
    import numpy as np

    from runkit.atomic import atomic_write

    env.reset(seed=seed)
    frame = env.render()
    if not isinstance(frame, np.ndarray):
        raise ValueError(f"write_frame needs an env with render_mode='rgb_array', got {env.render_mode!r}")
    atomic_write(path, lambda f: f.write(iio.imwrite("<bytes>", frame, extension=".png")))


def report(
    results: list[EpisodeResult], policy: str, terrain: str, friction: float | None = None, seed_offset: int = 0
) -> dict[str, Any]:
    """The JSON-ready summary of a run (strict JSON: None where a value is missing): what ran,
    `episodes.summarise` and every episode."""
    summary = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in summarise(results).items()}
    return {"policy": policy, "terrain": terrain, "friction": friction, "seed_offset": seed_offset, **summary,
            "results": [r.to_dict() for r in results]}  # fmt: skip


def summary_rows(data: dict[str, Any]) -> dict[str, str]:
    """metric -> value as `python -m offroad_sim.evaluate` shows them, from a `report`."""
    n, results = data["episodes"], data["results"]
    frictions = sorted({r["friction"] for r in results})
    low, high = data["success_ci95"]
    time_to_goal = "no successes" if data["time_mean"] is None else f"{data['time_mean']:.2f} +- {data['time_std']:.2f}"
    return {
        "friction": f"{frictions[0]:.2f}" if len(frictions) == 1 else f"{frictions[0]:.2f} to {frictions[-1]:.2f}",
        "success rate": f"{data['success_rate']:.2f} ({sum(r['success'] for r in results)}/{n}), "
        f"95% CI [{low:.2f}, {high:.2f}]",
        "|roll| deg": f"{data['roll_mean']:.2f} +- {data['roll_std']:.2f}",
        "|pitch| deg": f"{data['pitch_mean']:.2f} +- {data['pitch_std']:.2f}",
        "time to goal s": time_to_goal,
        "outcomes": ", ".join(f"{k} {v}" for k, v in sorted(data["outcomes"].items())),
    }


def print_report(data: dict[str, Any]) -> None:
    """A `report` as a two-column rich table (`summary_rows`) on stdout."""
    from rich.console import Console
    from rich.table import Table

    n, first = data["episodes"], data["seed_offset"]
    table = Table(title=f"{data['policy']} on {data['terrain']}, {n} episodes (reset seeds {first}..{first + n - 1})")
    table.add_column("metric")
    table.add_column("value")
    for metric, value in summary_rows(data).items():
        table.add_row(metric, value)
    Console().print(table)


def print_viewed(viewed: Viewed, video: Path | None = None, frame: Path | None = None, fps: float = 0.0) -> None:
    """What `view_episodes` drove: each episode's outcome on stdout; the recording, the `video` (at `fps`
    frames per second) and the `frame` it wrote, on stderr."""
    for r in viewed.results:
        print(f"seed {r.seed}: {r.outcome} after {r.steps} steps ({r.time:.1f} s), "
              f"max |roll| {r.max_abs_roll:.1f} deg, max |pitch| {r.max_abs_pitch:.1f} deg")  # fmt: skip
    if viewed.recording is not None:
        print(f"recording: {viewed.recording} (open with `rerun {viewed.recording}`; see docs/viz.md)", file=sys.stderr)
    if video is not None:
        print(f"video: {video} ({viewed.video_frames} frames at {fps:g} fps)", file=sys.stderr)
    if frame is not None:
        print(f"frame: {frame}", file=sys.stderr)
