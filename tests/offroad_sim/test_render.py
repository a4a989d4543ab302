"""Rendering: rgb_array frames of each preset show the car and the terrain (pixel statistics against a frame
without the car), Gymnasium's RecordVideo and `python -m offroad_sim.view --video/--frame` write files that
read back, the backend choice fails clearly, an env without a render mode renders nothing, and (under a
virtual display, where xvfb-run exists) "human" mode and the dm_control viewer open."""

import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np
import pytest

import offroad_sim
from offroad_sim.config import OffroadNavConfig
from offroad_sim.driver import ScriptedDriver
from offroad_sim.env import OffroadNavEnv
from offroad_sim.render import RenderError, backend_candidates, gl_context
from terrains import PRESETS

SHORT = OffroadNavConfig(time_limit=1.0)
"""10 control steps per episode."""


@pytest.fixture(scope="module", autouse=True)
def needs_offscreen_rendering():
    """Skip (with the reason) where no OpenGL backend works: the render code itself says why."""
    try:
        gl_context(16, 16)[1].free()
    except RenderError as err:
        pytest.skip(str(err))


def car_pixels(env: OffroadNavEnv) -> tuple[np.ndarray, np.ndarray]:
    """(the frame, the mask of pixels that change when the car's geoms turn transparent)."""
    frame = env.render()
    car = env.model.geom_bodyid > 0  # every geom but the terrain's belongs to the car
    rgba = env.model.geom_rgba.copy()
    env.model.geom_rgba[car, 3] = 0.0
    try:
        without = env.render()
    finally:
        env.model.geom_rgba[:] = rgba
    return frame, without, np.abs(frame.astype(int) - without.astype(int)).max(axis=2) > 24


@pytest.mark.parametrize("preset", PRESETS)
def test_an_rgb_array_frame_shows_the_car_and_the_terrain(preset):
    env = OffroadNavEnv(terrain=preset, render_mode="rgb_array")
    env.reset(seed=1)
    for camera, (low, high) in {"chase": (0.02, 0.25), "top": (0.003, 0.05)}.items():
        env.camera = camera
        frame, without, mask = car_pixels(env)
        assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8  # the documented default
        assert low < mask.mean() < high, (camera, mask.mean())  # the car covers a plausible share of the frame
        rows, cols = np.nonzero(mask)
        assert abs(cols.mean() / 640 - 0.5) < 0.15, camera  # ... around the middle: the camera follows it
        red, green, blue = frame[mask].astype(float).mean(axis=0)
        assert red > green > blue, camera  # orange body, dark wheels
        ground = without[240:] if camera == "chase" else without  # the chase camera's sky is the top half
        assert ground.std() > 3, camera  # the terrain is shaded, not a flat colour
        if camera == "chase":  # sky, ground and car (the top view of the route's flat start holds only the
            assert frame.std() > 10  # car on gently rolling ground: std 7.4 on grass, seed 1)
    env.close()


def test_the_overview_has_the_car_and_the_goal_marker_in_view(monkeypatch):
    import offroad_sim.render as render

    env = OffroadNavEnv(terrain="rock", render_mode="rgb_array", camera="overview")
    for seed in range(3):
        env.reset(seed=seed)
        frame, _, car = car_pixels(env)
        monkeypatch.setattr(render, "GOAL_RGBA", (*render.GOAL_RGBA[:3], 0.0))
        monkeypatch.setattr(render, "POLE_RGBA", (*render.POLE_RGBA[:3], 0.0))
        goal = np.abs(frame.astype(int) - env.render().astype(int)).max(axis=2) > 24
        monkeypatch.undo()
        assert car.sum() > 50 and goal.sum() > 50, (seed, car.sum(), goal.sum())
        rows, cols = np.nonzero(goal)
        assert rows.mean() < np.nonzero(car)[0].mean(), seed  # the goal lies ahead, higher in the frame
    env.close()


def test_a_new_terrain_is_drawn_after_a_reset():
    """The renderer uploads the heightfield again when the next episode's map differs."""
    env = OffroadNavEnv(terrain="rock", render_mode="rgb_array", camera="top", width=160, height=120)
    env.reset(seed=1)
    env.render()
    env.reset(seed=2)
    fresh = OffroadNavEnv(terrain="rock", render_mode="rgb_array", camera="top", width=160, height=120)
    fresh.reset(seed=2)
    assert np.array_equal(env.render(), fresh.render())
    env.close()
    fresh.close()


def test_frames_follow_the_state_and_size_and_the_env_still_pickles():
    env = OffroadNavEnv(terrain="grass", render_mode="rgb_array", width=160, height=120, config=SHORT)
    env.reset(seed=2)
    first = env.render()
    for _ in range(5):
        env.step(np.array([0.5, 1.0]))
    assert first.shape == (120, 160, 3) and not np.array_equal(first, env.render())
    copy = pickle.loads(pickle.dumps(env))  # the GL context stays behind; the copy makes its own
    assert np.array_equal(copy.render(), env.render())
    copy.close()
    env.close()


def test_without_a_render_mode_nothing_is_rendered_and_human_needs_a_display(monkeypatch):
    env = OffroadNavEnv(terrain="grass", config=SHORT)
    env.reset(seed=0)
    env.step(np.zeros(2))
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert env.render() is None
    assert env.renderer is None
    if "human" not in OffroadNavEnv.metadata["render_modes"]:  # no display here
        with pytest.raises(ValueError, match="human needs a display"):
            OffroadNavEnv(terrain="grass", render_mode="human")
    with pytest.raises(ValueError, match="unknown camera"):
        OffroadNavEnv(terrain="grass", camera="wheel")


def test_gymnasium_env_checker_passes_with_rendering():
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make(offroad_sim.ENV_ID, terrain="grass", render_mode="rgb_array", width=64, height=48).unwrapped)


def test_record_video_writes_a_playable_video(tmp_path):
    env = gym.make(offroad_sim.ENV_ID, terrain="rock", config=SHORT, render_mode="rgb_array", width=160, height=120)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda episode: episode == 0)
    env.reset(seed=0)
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(np.array([0.3, 1.0]))
    env.close()
    (video,) = (tmp_path / "videos").glob("*.mp4")
    with imageio.get_reader(video) as reader:
        frames = [f for f in reader]  # no list(): the reader reports an infinite length
        fps = reader.get_meta_data()["fps"]
    assert fps == 10
    # the reset frame and ten steps; moviepy's writer drops a clip's last frame
    assert len(frames) in (10, 11) and frames[0].shape == (120, 160, 3)
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 1  # the car moved


def test_view_writes_a_video_and_a_frame(tmp_path, capsys, monkeypatch):
    import offroad_sim.env
    from offroad_sim.cli.view import main

    monkeypatch.setattr(offroad_sim.env, "OffroadNavConfig", lambda: SHORT)  # 10-step episodes: fewer frames
    video, frame = tmp_path / "rock.mp4", tmp_path / "rock.png"
    main(["--terrain", "rock", "--policy", "scripted", "--episodes", "2", "--seed-offset", "5", "--video", str(video),
          "--frame", str(frame), "--width", "96", "--height", "64", "--no-progress"])  # fmt: skip
    lines = capsys.readouterr()
    steps = sum(int(line.split(" after ")[1].split()[0]) for line in lines.out.splitlines())
    with imageio.get_reader(video) as reader:
        frames = [f for f in reader]  # no list(): the reader reports an infinite length
    assert len(frames) == steps + 2 and frames[0].shape == (64, 96, 3)  # a frame per reset and per step
    image = iio.imread(frame)
    assert image.shape == (64, 96, 3) and image.std() > 3
    assert f"video: {video}" in lines.err and not list(tmp_path.glob(".*"))  # no partial file left


def test_the_backend_choice_fails_with_a_clear_message(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "disable")
    with pytest.raises(RenderError, match="rendering is turned off"):
        backend_candidates()
    monkeypatch.setenv("MUJOCO_GL", "vulkan")
    with pytest.raises(RenderError, match="not one of glfw, egl, osmesa"):
        OffroadNavEnv(terrain="grass", render_mode="rgb_array").render()
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not __import__("sys").platform.startswith(("darwin", "win")):
        assert backend_candidates() == ("egl", "osmesa")


def test_rerun_recording_holds_the_camera_frames(tmp_path):
    rr = pytest.importorskip("rerun")
    from offroad_sim.viz import EpisodeRecorder, record_episode

    env = OffroadNavEnv(terrain="grass", config=SHORT, render_mode="rgb_array", width=96, height=64)
    path = tmp_path / "frames.rrd"
    with EpisodeRecorder(path, name="test", frames=True) as recorder:
        result = record_episode(env, ScriptedDriver().act, seed=3, recorder=recorder, label="seed3")
    store = rr.chunk.RrdReader(path).store()
    images = [c for c in store.stream().to_chunks() if c.entity_path == "/episodes/seed3/camera"]
    assert sum(c.num_rows for c in images) == result.steps + 1


DISPLAY_CHECK = """
import os, threading, numpy as np
from offroad_sim.env import OffroadNavEnv
env = OffroadNavEnv(terrain="rock", render_mode="human")
env.reset(seed=0)
for _ in range(5):
    env.step(np.array([0.0, 1.0]))
print("human", env.metadata["render_modes"], env._viewer.is_running())
env.close()
from dm_control import viewer
from offroad_sim.dm_control_env import load
threading.Timer(4.0, lambda: (print("viewer ran", flush=True), os._exit(0))).start()
viewer.launch(load)
"""


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (Debian: apt-get install xvfb)")
def test_human_mode_and_the_dm_control_viewer_open_where_a_display_exists(tmp_path):
    run = subprocess.run(["xvfb-run", "-a", sys.executable, "-c", DISPLAY_CHECK], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(Path.cwd())})  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    assert "human ['rgb_array', 'human'] True" in run.stdout and "viewer ran" in run.stdout
