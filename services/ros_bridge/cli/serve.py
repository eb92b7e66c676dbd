"""``python -m services.ros_bridge [serve]``: publish each robot's groups as ROS 2 CDR messages.

``--robot`` takes one id, a comma list or ``'*'`` (every robot; env GROWL_ROS_ROBOTS, else
GROWL_GROUPER_ROBOTS, else GROWL_ROBOT). ``--ros-prefix`` (env GROWL_ROS_PREFIX, default
``ros/{robot}``) is where the keys go, ``{robot}`` being replaced by each payload's robot; serving more
than one robot needs ``{robot}`` in it. ``--frame-name FRAME=ROS_FRAME`` (repeatable; env
GROWL_ROS_FRAME_NAMES, comma list) renames a payload's coordinate frame in the ROS headers, e.g.
``robot=base_link``. Plus the shared ``--namespace/--connect/...`` (common/runtime/service_args.py).
"""

from __future__ import annotations

import argparse
import os

from common.keys import RobotSelection
from common.runtime.keyed_inbox import DEFAULT_MAX_KEYS
from common.runtime.service import setup_logging
from common.runtime.service_args import add_service_arguments
from common.runtime.zenoh_config import settings_from_args
from services.ros_bridge.step import DEFAULT_PREFIX, ROBOT_FIELD, check_prefix

PROG = "python -m services.ros_bridge"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--ros-prefix",
        default=os.environ.get("GROWL_ROS_PREFIX", DEFAULT_PREFIX),
        type=prefix_key,
        help="key prefix of the ROS messages, e.g. bot1/ros/{robot}; {robot} is each payload's robot; a leading '/' "
        "(ROS topic style) is dropped (env GROWL_ROS_PREFIX; default %(default)s)",
    )
    env_names = [item for item in os.environ.get("GROWL_ROS_FRAME_NAMES", "").split(",") if item.strip()]
    parser.add_argument(
        "--frame-name",
        action="append",
        default=env_names,
        metavar="FRAME=ROS_FRAME",
        help="ROS frame id for a payload frame_id, e.g. robot=base_link (repeatable; env GROWL_ROS_FRAME_NAMES, comma list)",
    )
    parser.add_argument(
        "--max-robots",
        type=int,
        default=env_int("GROWL_MAX_ROBOTS", DEFAULT_MAX_KEYS),
        help="with --robot '*': most robots served; further ones are refused (env GROWL_MAX_ROBOTS; default %(default)s)",
    )
    add_service_arguments(parser)
    for action in parser._actions:
        if action.dest == "robot":
            action.default = os.environ.get("GROWL_ROS_ROBOTS") or os.environ.get("GROWL_GROUPER_ROBOTS") or action.default
            action.help = (
                "robot id, a comma list of ids, or '*' for every robot of the namespace (env GROWL_ROS_ROBOTS, "
                "else GROWL_GROUPER_ROBOTS, else GROWL_ROBOT; default %(default)s)"
            )


def env_int(name: str, default: int) -> int:
    """An integer environment variable; ``SystemExit`` naming it when it is not one (no traceback)."""
    value = os.environ.get(name, "").strip()
    try:
        return int(value) if value else default
    except ValueError:
        raise SystemExit(f"{PROG}: env {name} must be an integer, got {value!r}") from None


def prefix_key(text: str) -> str:
    """The Zenoh key prefix of ``--ros-prefix``: written as a ROS topic (``/ros/{robot}``) or as a
    key (``ros/{robot}``), the bridge's key has no leading or trailing '/'."""
    return text.strip("/")


def parse_frame_names(items: list[str]) -> dict[str, str]:
    """``{payload frame: ROS frame}`` from ``FRAME=ROS_FRAME`` items; ``ValueError`` naming a bad one."""
    out: dict[str, str] = {}
    for item in items:
        frame, sep, ros = (part.strip() for part in item.partition("="))
        if not sep or not frame or not ros or any(c.isspace() for c in frame + ros):
            raise ValueError(f"--frame-name expects FRAME=ROS_FRAME without spaces, e.g. robot=base_link; got {item!r}")
        if frame in out and out[frame] != ros:
            raise ValueError(f"--frame-name: frame {frame!r} named twice ({out[frame]!r} and {ros!r})")
        out[frame] = ros
    return out


def selection_from_args(args: argparse.Namespace) -> RobotSelection:
    """The robots to serve; ``SystemExit`` naming the flag when unusable (also a prefix that would put
    several robots' messages on the same keys)."""
    try:
        selection = RobotSelection.parse(args.robot)
        if args.max_robots < 1:
            raise ValueError(f"--max-robots must be >= 1, got {args.max_robots}")
        check_prefix(args.ros_prefix)
    except ValueError as exc:
        raise SystemExit(f"{PROG}: --robot {args.robot!r}, --ros-prefix {args.ros_prefix!r}: {exc}") from None
    if (selection.every or len(selection.robots) > 1) and ROBOT_FIELD not in args.ros_prefix:
        raise SystemExit(
            f"{PROG}: --ros-prefix {args.ros_prefix!r} has no {ROBOT_FIELD}, so robots {selection.spec!r} would share its keys"
        )
    return selection


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from services.ros_bridge.service import run_ros_bridge

    selection = selection_from_args(args)
    frame_names = parse_frame_names(args.frame_name)
    return run_ros_bridge(args.namespace, settings_from_args(args), selection, args.ros_prefix, frame_names, args.max_robots)
