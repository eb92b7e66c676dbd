"""``python -m services.sources replay --dataset NAME [--rate 10] [--loop] [--limit N] [--robots N]``.

``--robots N`` simulates N robots ``<robot>0 .. <robot>N-1`` (``--robot`` is the prefix), each
publishing on its own ``<ns>/<robot>/people`` at ``--rate`` frames per second, interleaved evenly in
time; ``--limit`` then counts frames per robot. E.g. 20 robots at 10 fps for a grouper serving
``--robot '*'``::

    python -m services.sources replay --dataset salsa_ps --robots 20 --rate 10 --loop
"""

from __future__ import annotations

import argparse
import logging

from common.keys import Keys
from common.runtime.service import setup_logging
from common.runtime.service_args import add_service_arguments, keys_from_args
from common.runtime.zenoh_config import open_session, settings_from_args

log = logging.getLogger("growl.replay")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--dataset", required=True, help="dataset name under ../shared/datasets (e.g. salsa_ps) or a frames.jsonl path"
    )
    parser.add_argument(
        "--orientation", choices=("head", "body"), default="head", help="which facing direction to send (SALSA has both)"
    )
    parser.add_argument("--rate", type=float, default=10.0, help="frames per second (default %(default)s)")
    parser.add_argument("--limit", type=int, default=None, help="stop after N frames (per robot with --robots)")
    parser.add_argument(
        "--robots",
        type=int,
        default=None,
        help="simulate N robots <robot>0..<robot>N-1 (--robot is the prefix), each at --rate fps",
    )
    parser.add_argument("--start", type=int, default=0, help="first frame index (default 0)")
    parser.add_argument("--loop", action="store_true", help="start again at the end")
    parser.add_argument(
        "--wait-subscriber", type=float, default=10.0, help="seconds to wait for a grouper before sending (default %(default)s)"
    )
    add_service_arguments(parser, default_mode="peer")


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from common.messages import people
    from common.scene_io import read_frames
    from services.sources.pacing import Pacer, declare_source_publisher, stop_on_signals
    from services.sources.replay import dataset_path, interleaved_sends, people_from_frame, simulated_robot_ids

    path = dataset_path(args.dataset)
    frames = read_frames(path, orientation=args.orientation)[args.start :]
    if not frames:
        raise ValueError(f"{path}: no frames from index {args.start}")
    if args.robots is None:
        robots: tuple[str, ...] = (keys_from_args(args).robot,)
    else:
        robots = simulated_robot_ids(args.robot, args.robots)
    keys = {robot: Keys(args.namespace, robot) for robot in robots}
    name = path.parent.name
    stop = stop_on_signals()
    with open_session(settings_from_args(args)) as session:
        pubs = {}
        for robot in robots:  # the grouper is usually up by the first one: the rest do not wait long
            pubs[robot] = declare_source_publisher(session, keys[robot].people, people.SCHEMA, args.wait_subscriber, stop, log)
        pacer = Pacer(args.rate * len(robots), stop)  # robot frames interleaved evenly within each period
        sent = 0
        where = keys[robots[0]].people if len(robots) == 1 else f"{len(robots)} robots ({robots[0]}..{robots[-1]})"
        log.info("replaying %d frames of %s on %s at %.1f fps each", len(frames), path, where, args.rate)
        limit = None if args.limit is None else args.limit * len(robots)
        for send in interleaved_sends(robots, len(frames), loop=args.loop):
            if stop.is_set() or (limit is not None and sent >= limit):
                break
            frame = frames[send.index]
            pubs[send.robot].put(people.encode(people_from_frame(frame, send.robot, args.start + send.index, name)))
            sent += 1
            if not pacer.wait():
                break
        log.info("sent %d frames", sent)
    return 0
