"""``python -m services.sources ros-camera [--depth-topic KEY] [--colour-topic KEY | --compressed-topic KEY | --no-colour]
[--info-topic KEY] --camera-height M (--camera-pitch RAD | --pitch-deg DEG)``.

Turns a ROS 2 RGB-D driver's topics, bridged to Zenoh by zenoh-bridge-ros2dds (topic ``/a/b`` ->
key ``a/b``, raw CDR), into ``growl.camera_frame`` payloads on ``<ns>/<robot>/camera/rgbd``. The
defaults are the topics of realsense2_camera (4.x, ``align_depth.enable:=true``) under its default
``/camera/camera`` namespace and node name. Depth must be registered (aligned) to the colour image.
ROS images carry no mounting pose, so the camera's height and pitch are required (flags or env
``GROWL_CAMERA_HEIGHT``, ``GROWL_CAMERA_PITCH``); see deploy/README.md.
"""

from __future__ import annotations

import argparse
import math

from common.cli import UserError
from common.messages.limits import LIMITS
from common.runtime.service import setup_logging
from common.runtime.service_args import add_camera_pose_arguments, add_service_arguments, keys_from_args
from common.runtime.zenoh_config import settings_from_args

DEPTH_TOPIC = "camera/camera/aligned_depth_to_color/image_raw"
COLOUR_TOPIC = "camera/camera/color/image_raw"
INFO_TOPIC = "camera/camera/aligned_depth_to_color/camera_info"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--depth-topic", default=DEPTH_TOPIC, metavar="KEY", help="depth Image key, 16UC1 mm or 32FC1 m (default %(default)s)"
    )
    colour = parser.add_mutually_exclusive_group()
    colour.add_argument(
        "--colour-topic", default=None, metavar="KEY", help=f"colour Image key, rgb8 or bgr8 (default {COLOUR_TOPIC})"
    )
    colour.add_argument(
        "--compressed-topic",
        default=None,
        metavar="KEY",
        help="colour CompressedImage key (JPEG or PNG), instead of --colour-topic",
    )
    colour.add_argument("--no-colour", action="store_true", help="depth only (the depth detector needs no colour)")
    parser.add_argument(
        "--info-topic", default=INFO_TOPIC, metavar="KEY", help="CameraInfo key of the depth image (default %(default)s)"
    )
    parser.add_argument(
        "--pitch-deg", type=float, default=None, help="downward tilt in degrees, instead of --camera-pitch in radians"
    )
    parser.add_argument(
        "--max-gap-ms", type=float, default=20.0, help="largest depth-colour stamp difference that pairs (default %(default)s)"
    )
    parser.add_argument("--buffer", type=int, default=8, help="messages per topic waiting for a partner (default %(default)s)")
    parser.add_argument("--depth-format", choices=("raw", "png"), default="raw", help="depth encoding (default %(default)s)")
    parser.add_argument("--source", default="ros", help="the camera frames' source field (default %(default)s)")
    add_camera_pose_arguments(parser)
    for action in parser._actions:  # a ROS image carries no mount, so here they are required, not overrides
        if action.dest == "camera_height":
            low, high = LIMITS.camera_height_m
            action.help = f"optical centre height above the floor, metres, {low:g}-{high:g} (env GROWL_CAMERA_HEIGHT; required)"
        elif action.dest == "camera_pitch":
            limit = LIMITS.pitch_abs_rad
            action.help = f"downward tilt, radians, within +-{limit:g} (env GROWL_CAMERA_PITCH; it or --pitch-deg required)"
    add_service_arguments(parser)


def topic_key(topic: str, flag: str) -> str:
    """The Zenoh key of a ROS topic as zenoh-bridge-ros2dds maps it: without the leading '/'. A
    wildcard is refused: one key must carry one topic, else depth images of two cameras would mix."""
    key = topic.strip().strip("/")
    if not key or "//" in key or any(c in key for c in " #?$*"):
        raise UserError(f"{flag}: {topic!r} is not a topic name or Zenoh key (e.g. {DEPTH_TOPIC})")
    return key


def mount_from_args(args: argparse.Namespace) -> tuple[float, float]:
    """(height_m, pitch_rad); both must be given, since a ROS image says nothing about its mount."""
    if args.camera_height is None:
        raise UserError(
            "ros-camera: give the height of the camera's optical centre above the floor in metres "
            "(--camera-height M or env GROWL_CAMERA_HEIGHT)"
        )
    if args.pitch_deg is not None and args.camera_pitch is not None:
        raise UserError("ros-camera: give the pitch once, --pitch-deg or --camera-pitch (or env GROWL_CAMERA_PITCH)")
    if args.pitch_deg is None and args.camera_pitch is None:
        raise UserError(
            "ros-camera: give the camera's downward tilt (--pitch-deg DEG, or --camera-pitch RAD / env GROWL_CAMERA_PITCH; "
            "0 = level, positive = looking down)"
        )
    pitch = math.radians(args.pitch_deg) if args.pitch_deg is not None else float(args.camera_pitch)
    from services.sources.ros_rgbd import check_mount

    pitch_flag = "--pitch-deg" if args.pitch_deg is not None else "--camera-pitch (or env GROWL_CAMERA_PITCH)"
    try:  # the camera frame's limits, before any frame comes: else every frame would be refused
        check_mount(float(args.camera_height), pitch, "--camera-height (or env GROWL_CAMERA_HEIGHT)", pitch_flag)
    except ValueError as exc:
        raise UserError(f"ros-camera: {exc}") from None
    return float(args.camera_height), pitch


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from services.sources.ros_camera import run_ros_camera
    from services.sources.ros_camera_step import IMAGE_TYPE, RosCameraTopics
    from services.sources.ros_rgbd import COMPRESSED_TYPE

    height_m, pitch_rad = mount_from_args(args)
    if not args.max_gap_ms >= 0:  # NaN too
        raise UserError(f"ros-camera: --max-gap-ms must be >= 0 milliseconds, got {args.max_gap_ms}")
    if args.buffer < 1:
        raise UserError(f"ros-camera: --buffer must be >= 1 message per topic, got {args.buffer}")
    colour: str | None = None
    colour_type = IMAGE_TYPE
    if args.compressed_topic is not None:
        colour, colour_type = topic_key(args.compressed_topic, "--compressed-topic"), COMPRESSED_TYPE
    elif not args.no_colour:
        colour = topic_key(args.colour_topic or COLOUR_TOPIC, "--colour-topic")
    topics = RosCameraTopics(
        depth=topic_key(args.depth_topic, "--depth-topic"),
        info=topic_key(args.info_topic, "--info-topic"),
        colour=colour,
        colour_type=colour_type,
    )
    return run_ros_camera(
        keys_from_args(args),
        settings_from_args(args),
        topics,
        height_m=height_m,
        pitch_rad=pitch_rad,
        source=args.source,
        max_gap_ns=int(args.max_gap_ms * 1e6),
        buffer=args.buffer,
        depth_format=args.depth_format,
    )
