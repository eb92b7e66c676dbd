"""``python -m services.sources demo [--rate 10] [--hold 4] [--seed 0] [--duration S | --frames N]``.

Publishes ``growl.camera_frame`` payloads on ``<ns>/<robot>/camera/rgbd``: RGB as JPEG, depth raw
(``--depth-format png`` for a network link), with ground truth attached.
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
    parser.add_argument("--hold", type=float, default=4.0, help="seconds each scene lasts before the next (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the scene sequence (default %(default)s)")
    parser.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    parser.add_argument("--frames", type=int, default=None, help="stop after N frames")
    parser.add_argument("--depth-format", choices=("raw", "png"), default="raw", help="depth encoding (default %(default)s)")
    parser.add_argument("--rgb-format", choices=("jpeg", "raw"), default="jpeg", help="colour encoding (default %(default)s)")
    parser.add_argument(
        "--render-scale", type=float, default=1.0, help="ray-cast resolution factor, <1 is faster (default %(default)s)"
    )
    parser.add_argument("--no-walkers", action="store_true", help="scenes without walking people")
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
    from services.sources.demo_camera import DemoScenario, camera_frame_message
    from services.sources.pacing import Pacer, declare_source_publisher, stop_on_signals

    # the same override path as the detector and orientation steps (from_dict checks each value)
    camera = CameraModel.from_dict({**DEFAULT_CAMERA.to_dict(), **camera_pose_from_args(args)})
    keys = keys_from_args(args)
    layout = {"n_walkers": (0, 0)} if args.no_walkers else {}
    scenario = DemoScenario(args.seed, args.rate, args.hold, camera, args.render_scale, layout)
    stop = stop_on_signals()
    with open_session(settings_from_args(args)) as session:
        pub = declare_source_publisher(session, keys.camera_frame, camera_frame.SCHEMA, args.wait_subscriber, stop, log)
        log.info("demo camera on %s at %.1f fps, scenes of %.1f s, seed %d", keys.camera_frame, args.rate, args.hold, args.seed)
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
