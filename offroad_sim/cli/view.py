"""Drive a few episodes with a policy: record them for the Rerun viewer, as a video, or as a frame.

    python -m offroad_sim.view --terrain rock --policy policies/grass [--episodes 3] [--rerun spawn] [--force]
    python -m offroad_sim.view --terrain rock --policy scripted --episodes 1 --video rock.mp4 [--camera top]
    python -m offroad_sim.view --terrain rock --policy scripted --episodes 1 --frame docs/img/rock_field.png

--rerun spawn (the default, unless --video or --frame is given) opens a viewer when a display exists, else
saves the recording to a file (docs/viz.md). --video writes every episode into one MP4 at real time; --frame
writes the first episode's first frame as a PNG (offroad_sim.evaluation.view_episodes). Episode i starts from
env.reset(seed=seed_offset + i), as in offroad_sim.evaluate.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from offroad_sim.cli.common import RERUN_SPAWN, add_rerun_argument
from offroad_sim.cli.evaluate import add_run_arguments, checked_env_and_policy
from offroad_sim.evaluation import print_viewed, view_episodes
from offroad_sim.render import CAMERAS
from runkit.cli import ArgumentParser, check_output_file, positive_int
from runkit.errors import UsageError, fail


def build_parser() -> argparse.ArgumentParser:
    parser = ArgumentParser(prog="python -m offroad_sim.view", description=__doc__)
    add_run_arguments(parser, episodes=3, outputs="--rerun, --video or --frame file")
    add_rerun_argument(parser, "the episodes (default: spawn, unless --video or --frame is given)")
    parser.add_argument("--rerun-frames", action="store_true", help="also record the camera frames (--camera)")
    parser.add_argument("--video", type=Path, metavar="PATH.mp4", help="write the episodes as an MP4 video")
    parser.add_argument("--frame", type=Path, metavar="PATH.png", help="write the first episode's first frame")
    parser.add_argument("--camera", choices=CAMERAS, default=None,
                        help="chase: behind the car; top: above it, north up; overview: behind and above the car, "
                        "the goal in view (default: overview with --frame, else chase)")  # fmt: skip
    parser.add_argument("--width", type=positive_int, default=640, help="frame width, pixels")
    parser.add_argument("--height", type=positive_int, default=480, help="frame height, pixels")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    args.camera = args.camera or ("overview" if args.frame else "chase")
    name = f"view-{args.terrain}"
    if args.rerun is None and (args.rerun_frames or not (args.video or args.frame)):
        args.rerun = RERUN_SPAWN
    try:
        for flag, path, suffix in (("--video", args.video, ".mp4"), ("--frame", args.frame, ".png")):
            if path is not None:
                check_output_file(path, flag, args.force, suffixes=(suffix,))
    except UsageError as err:
        fail(str(err))
    rendering = bool(args.video or args.frame or args.rerun_frames)
    env, act = checked_env_and_policy(args, name, render_mode="rgb_array" if rendering else None,
                                      camera=args.camera, width=args.width, height=args.height)  # fmt: skip
    from offroad_sim.render import RenderError

    try:
        viewed = view_episodes(env, act, args.episodes, args.seed_offset, video=args.video, frame=args.frame,
                               rerun=args.rerun, name=name, rerun_frames=args.rerun_frames,
                               mesh_cell=args.mesh_cell, progress=not args.no_progress)  # fmt: skip
    except RenderError as err:
        fail(str(err))
    print_viewed(viewed, args.video, args.frame, env.metadata["render_fps"])


if __name__ == "__main__":
    main()
