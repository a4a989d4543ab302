"""Rendering cost per frame of OffroadNavEnv (render_mode "rgb_array"), printed as JSON.

    python -m benchmarks.render [--terrain rock] [--frames 50] [--width 640] [--height 480]

For each camera: the median wall time of env.render() over `frames` frames, one after each env.step of a
random-action run (resets included), beside the median env.step itself, and frames per second. The first
frame, which makes the OpenGL context and uploads the heightfield, is timed apart (first_frame_ms). The
OpenGL backend and renderer are named: "llvmpipe" is Mesa's software renderer, on the CPU. A frame costs
about the same at any size here: drawing the 400 x 400 heightfield's triangles dominates.
"""

from __future__ import annotations

import json
import time

import numpy as np

from offroad_sim import constants as C
from offroad_sim.env import OffroadNavEnv
from runkit.cli import ArgumentParser, positive_int
from terrains import PRESETS


def measure(terrain: str, frames: int, width: int, height: int, seed: int = 0) -> dict[str, object]:
    """Per camera: median ms of a frame and of the step before it (see the module docstring)."""
    env = OffroadNavEnv(terrain=terrain, render_mode="rgb_array", width=width, height=height)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    env.render()
    first = time.perf_counter() - start
    from OpenGL import GL  # the renderer's context is current

    report: dict[str, object] = {
        "terrain": terrain,
        "frame": [height, width, 3],
        "backend": env.renderer.backend,
        "gl_renderer": GL.glGetString(GL.GL_RENDERER).decode(),
        "first_frame_ms": round(1000 * first, 1),
    }
    for camera in C.CAMERAS:
        env.camera = camera
        step_times, frame_times = [], []
        for _ in range(frames):
            start = time.perf_counter()
            _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2))
            step_times.append(time.perf_counter() - start)
            start = time.perf_counter()
            env.render()
            frame_times.append(time.perf_counter() - start)
            if terminated or truncated:
                env.reset()
        frame_ms = 1000 * float(np.median(frame_times))
        report[camera] = {
            "frame_ms": round(frame_ms, 2),
            "step_ms": round(1000 * float(np.median(step_times)), 2),
            "frames_per_s": round(1000 / frame_ms, 1),
        }
    env.close()
    return report


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="python -m benchmarks.render", description=__doc__)
    parser.add_argument("--terrain", choices=sorted(PRESETS), default="rock", help="terrain preset")
    for flag, default, unit in (("--frames", 50, "frames per camera"), ("--width", 640, "frame width, pixels"),
                                ("--height", 480, "frame height, pixels")):  # fmt: skip
        parser.add_argument(flag, type=positive_int, default=default, help=unit)
    args = parser.parse_args(argv)
    print(json.dumps(measure(args.terrain, args.frames, args.width, args.height)))


if __name__ == "__main__":
    main()
