"""``python -m services.sources replay --dataset NAME [--rate 10] [--loop] [--limit N]``."""

from __future__ import annotations

import argparse
import logging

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
    parser.add_argument("--limit", type=int, default=None, help="stop after N frames")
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
    from services.sources.replay import dataset_path, people_from_frame

    path = dataset_path(args.dataset)
    frames = read_frames(path, orientation=args.orientation)[args.start :]
    if not frames:
        raise ValueError(f"{path}: no frames from index {args.start}")
    keys = keys_from_args(args)
    name = path.parent.name
    stop = stop_on_signals()
    with open_session(settings_from_args(args)) as session:
        pub = declare_source_publisher(session, keys.people, people.SCHEMA, args.wait_subscriber, stop, log)
        pacer = Pacer(args.rate, stop)
        sent = 0
        log.info("replaying %d frames of %s on %s at %.1f fps", len(frames), path, keys.people, args.rate)
        while not stop.is_set():
            for index, frame in enumerate(frames):
                if stop.is_set() or (args.limit is not None and sent >= args.limit):
                    break
                pub.put(people.encode(people_from_frame(frame, keys.robot, args.start + index, name)))
                sent += 1
                if not pacer.wait():
                    break
            if not args.loop or (args.limit is not None and sent >= args.limit):
                break
        log.info("sent %d frames", sent)
    return 0
