"""Command-line flags every service shares (namespace, robot, logging, Zenoh), with env overrides."""

from __future__ import annotations

import argparse
import os

from common.keys import DEFAULT_NAMESPACE, DEFAULT_ROBOT, Keys
from common.runtime.zenoh_config import add_zenoh_arguments


def add_service_arguments(parser: argparse.ArgumentParser, default_mode: str = "peer") -> None:
    parser.add_argument(
        "--namespace",
        default=os.environ.get("GROWL_NS", DEFAULT_NAMESPACE),
        help="key namespace (env GROWL_NS; default %(default)s)",
    )
    parser.add_argument(
        "--robot",
        default=os.environ.get("GROWL_ROBOT", DEFAULT_ROBOT),
        help="robot id used in every key (env GROWL_ROBOT; default %(default)s)",
    )
    parser.add_argument(
        "--log-level",
        default=os.environ.get("GROWL_LOG_LEVEL", "INFO"),
        choices=("DEBUG", "INFO", "WARNING", "ERROR"),
        help="(env GROWL_LOG_LEVEL; default %(default)s)",
    )
    add_zenoh_arguments(parser, default_mode)


def keys_from_args(args: argparse.Namespace) -> Keys:
    return Keys(args.namespace, args.robot)


def add_camera_pose_arguments(parser: argparse.ArgumentParser) -> None:
    """Camera mount flags: override the pose that incoming camera frames carry (a driver that does
    not know how the camera is mounted), or set the demo camera's pose."""
    g = parser.add_argument_group("camera pose")
    g.add_argument(
        "--camera-height",
        type=float,
        default=_env_float("GROWL_CAMERA_HEIGHT"),
        help="optical centre height above the floor, metres (env GROWL_CAMERA_HEIGHT; default: from each frame)",
    )
    g.add_argument(
        "--camera-pitch",
        type=float,
        default=_env_float("GROWL_CAMERA_PITCH"),
        help="downward tilt, radians (env GROWL_CAMERA_PITCH; default: from each frame)",
    )


def camera_pose_from_args(args: argparse.Namespace) -> dict[str, float]:
    out = {}
    if args.camera_height is not None:
        out["height_m"] = float(args.camera_height)
    if args.camera_pitch is not None:
        out["pitch_rad"] = float(args.camera_pitch)
    return out


def _env_float(name: str) -> float | None:
    value = os.environ.get(name)
    if value in (None, ""):
        return None
    try:
        return float(value)
    except ValueError:
        raise SystemExit(f"{name} must be a number, got {value!r}") from None
