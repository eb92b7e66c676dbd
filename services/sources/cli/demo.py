"""``python -m services.sources demo [--rate 10] [--seed 0] [--robot-motion turn:20] [--duration S | --frames N]``.

Publishes ``growl.camera_frame`` payloads on ``<ns>/<robot>/camera/rgbd``: RGB as JPEG, depth raw
(``--depth-format png`` for a network link), with ground truth attached. The default world is a
continuous simulation with persistent people (``--world continuous``); ``--world scenes [--hold S]``
is the older sequence of independent scenes (``--hold`` or ``--no-walkers`` alone imply it).
``--robot-motion`` moves the robot (continuous world only; each frame then carries its ``odom``
pose): ``turn:DEG_S``, ``sweep:DEG_S:AMPLITUDE_DEG`` or ``path:X,Y,YAW;X,Y,YAW[@SPEED]``
(``common/synthetic/robot_motion.py``).
"""

from __future__ import annotations

import argparse
import logging
import time

from common.runtime.service import setup_logging
from common.runtime.service_args import add_camera_pose_arguments, add_service_arguments, camera_pose_from_args, keys_from_args
from common.runtime.zenoh_config import open_session, settings_from_args

log = logging.getLogger("growl.demo")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rate", type=float, default=10.0, help="frames per second (default %(default)s)")
    parser.add_argument(
        "--world",
        choices=("continuous", "scenes"),
        default=None,
        help="continuous (the default): people walk in, join groups and leave, with persistent ids; scenes: independent scenes",
    )
    parser.add_argument("--hold", type=float, default=None, help="seconds each scene lasts (default 4); implies --world scenes")
    parser.add_argument(
        "--robot-motion",
        default="none",
        help="continuous world: none, turn:DEG_S, sweep:DEG_S:AMPLITUDE_DEG or path:X,Y,YAW;X,Y,YAW[@M_S] (default %(default)s)",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed of the scene sequence (default %(default)s)")
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    parser.add_argument("--frames", type=int, default=None, help="stop after N frames")
    parser.add_argument("--depth-format", choices=("raw", "png"), default="raw", help="depth encoding (default %(default)s)")
    parser.add_argument("--rgb-format", choices=("jpeg", "raw"), default="jpeg", help="colour encoding (default %(default)s)")
    parser.add_argument(
        "--render-scale", type=float, default=1.0, help="ray-cast resolution factor, <1 is faster (default %(default)s)"
    )
    parser.add_argument("--no-walkers", action="store_true", help="scenes without walking people; implies --world scenes")
    parser.add_argument(
        "--wait-subscriber",
        type=float,
        default=10.0,
        help="seconds to wait for a subscriber before sending (default %(default)s)",
    )
    add_camera_pose_arguments(parser)
    add_service_arguments(parser)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from common.camera import DEFAULT_CAMERA, CameraModel
    from common.messages import camera_frame
    from common.synthetic.robot_motion import parse_robot_motion
    from services.sources.demo_camera import DemoScenario, DemoWorld, camera_frame_message
    from services.sources.pacing import Pacer, declare_source_publisher, stop_on_signals

    # the same override path as the detector and orientation steps (from_dict checks each value)
    camera = CameraModel.from_dict({**DEFAULT_CAMERA.to_dict(), **camera_pose_from_args(args)})
    keys = keys_from_args(args)
    scenario: DemoScenario | DemoWorld
    world = args.world or ("scenes" if args.hold is not None or args.no_walkers else "continuous")
    if world == "scenes":
        if args.robot_motion != "none":
            raise SystemExit("demo: --robot-motion needs the continuous world (--world continuous)")
        layout = {"n_walkers": (0, 0)} if args.no_walkers else {}
        hold = 4.0 if args.hold is None else args.hold
        scenario = DemoScenario(args.seed, args.rate, hold, camera, args.render_scale, layout)
        what = f"scenes of {hold:.1f} s"
    else:
        if args.hold is not None or args.no_walkers:
            raise SystemExit("demo: --hold and --no-walkers apply to --world scenes only")
        try:
            motion = parse_robot_motion(args.robot_motion)
        except ValueError as exc:
            raise SystemExit(f"demo: --robot-motion: {exc}") from None
        scenario = DemoWorld(args.seed, args.rate, camera, args.render_scale, motion)
        what = f"a continuous world, robot motion {args.robot_motion}"
    stop = stop_on_signals()
    with open_session(settings_from_args(args)) as session:
        pub = declare_source_publisher(session, keys.camera_frame, camera_frame.SCHEMA, args.wait_subscriber, stop, log)
        log.info("demo camera on %s at %.1f fps, %s, seed %d", keys.camera_frame, args.rate, what, args.seed)
        pacer = Pacer(args.rate, stop)
        end = None if args.duration is None else time.monotonic() + args.duration
        seq = 0
        for frame in scenario.frames():
            if stop.is_set() or (end is not None and time.monotonic() >= end) or (args.frames is not None and seq >= args.frames):
                break
            msg = camera_frame_message(frame, keys.robot, seq, time.time_ns(), camera)
            pub.put(camera_frame.encode(msg, rgb_format=args.rgb_format, depth_format=args.depth_format))
            seq += 1
            if not pacer.wait():
                break
        log.info("sent %d frames", seq)
    return 0
