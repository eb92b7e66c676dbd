"""``python -m services.orientation [serve]``: run the orientation service.

``--model`` (env GROWL_ORIENTATION_MODEL; default the bundled model under models/orientation/),
``--mode metric|normalised`` (env GROWL_PLACEMENT_MODE), ``--runtime torch|cv2`` (env
GROWL_ORIENTATION_RUNTIME: the network in torch, or its ONNX export beside the weights in ``cv2.dnn``,
about half the time per crop, see docs/RESULTS.md), the person tracker's flags (``--tracking on|off``,
env GROWL_TRACKING; ``--min-hits``, ``--max-age-s``, ``--facing-time-constant-s``, ``--fuse-heading``,
``--track-colours on|off``, env GROWL_TRACK_MIN_HITS, GROWL_TRACK_MAX_AGE_S, GROWL_FACING_TIME_CONSTANT_S,
GROWL_FUSE_HEADING, GROWL_TRACK_COLOURS;
defaults those of ``services.orientation.tracking.TrackerParams``), plus the shared flags.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from dataclasses import replace

from common.cli import UserError
from common.runtime.service import setup_logging
from common.runtime.service_args import add_camera_pose_arguments, add_service_arguments, camera_pose_from_args, keys_from_args
from common.runtime.zenoh_config import settings_from_args
from services.orientation.tracking.params import TrackerParams

RUNTIMES = ("torch", "cv2")  # as services.orientation.orientation_model.RUNTIMES, without importing torch to parse flags


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--model",
        default=os.environ.get("GROWL_ORIENTATION_MODEL"),
        help="orientation model file (env GROWL_ORIENTATION_MODEL; default: the bundled one)",
    )
    parser.add_argument(
        "--mode",
        default=os.environ.get("GROWL_PLACEMENT_MODE", "metric"),
        choices=("metric", "normalised"),
        help="floor placement mode (env GROWL_PLACEMENT_MODE; default %(default)s)",
    )
    parser.add_argument(
        "--runtime",
        default=os.environ.get("GROWL_ORIENTATION_RUNTIME", "torch"),
        choices=RUNTIMES,
        help="run the network in torch or its ONNX export in cv2.dnn (env GROWL_ORIENTATION_RUNTIME; default %(default)s)",
    )
    parser.add_argument("--depth-buffer", type=int, default=8, help="depth frames kept for joining (default %(default)s)")
    parser.add_argument(
        "--threads",
        type=int,
        default=int(os.environ.get("GROWL_TORCH_THREADS", "1")),
        help="torch CPU threads (env GROWL_TORCH_THREADS; default %(default)s)",
    )
    add_tracking_arguments(parser)
    add_camera_pose_arguments(parser)
    add_service_arguments(parser)


def _number_flag(parser: argparse.ArgumentParser) -> Callable[[str, type, str, float, str], None]:
    """Adds a numeric flag whose default comes from an env variable. The default stays a string, so
    argparse converts it like a typed value: a bad env value is an error naming the flag, not a
    traceback at start-up."""

    def add(flag: str, kind: type, env_name: str, default: float, text: str) -> None:
        parser.add_argument(
            flag,
            type=kind,
            default=os.environ.get(env_name, str(default)),
            help=f"{text} (env {env_name}; default %(default)s)",
        )

    return add


def add_tracking_arguments(parser: argparse.ArgumentParser) -> None:
    """Flags of the person tracker (each with an env override, like the other flags)."""
    d = TrackerParams()
    env = os.environ.get
    parser.add_argument(
        "--tracking",
        choices=("on", "off"),
        default=env("GROWL_TRACKING", "on"),
        help="publish person tracks (on) or per-frame people, ids p0, p1, ... (off) (env GROWL_TRACKING; default %(default)s)",
    )
    number = _number_flag(parser)
    number("--min-hits", int, "GROWL_TRACK_MIN_HITS", d.min_hits, "frames a person must be measured in before being published")
    number("--max-age-s", float, "GROWL_TRACK_MAX_AGE_S", d.max_age_s, "seconds a track survives unmeasured, e.g. occluded")
    number(
        "--publish-coasting-s",
        float,
        "GROWL_TRACK_PUBLISH_COASTING_S",
        d.publish_coasting_s,
        "seconds a person missed in view is still published at the track's prediction, 0 = off",
    )
    number(
        "--facing-time-constant-s",
        float,
        "GROWL_FACING_TIME_CONSTANT_S",
        d.orientation_time_constant_s,
        "time constant of the per-track facing smoothing, 0 = off",
    )
    number(
        "--reid-max-distance-m",
        float,
        "GROWL_TRACK_REID_MAX_DISTANCE_M",
        d.reid_max_distance_m,
        "a person back in view within this distance (m) of a lost track of the same height takes its id, 0 = off",
    )
    number(
        "--gallery-keep-s",
        float,
        "GROWL_TRACK_GALLERY_KEEP_S",
        d.gallery_keep_s,
        "a track that ended is remembered this long (s) by its clothing colours, and a person back in view in "
        "those colours takes its id again, 0 = off",
    )
    parser.add_argument(
        "--track-colours",
        choices=("on", "off"),
        default=env("GROWL_TRACK_COLOURS", "on" if d.uses_colours else "off"),
        help="use the detections' colour signatures to tell people apart when they come back into view "
        "(env GROWL_TRACK_COLOURS; default %(default)s)",
    )
    parser.add_argument(
        "--fuse-heading",
        choices=("on", "off"),
        default=env("GROWL_FUSE_HEADING", "on" if d.fuse_heading else "off"),
        help="blend a walker's facing with its direction of motion (env GROWL_FUSE_HEADING; default %(default)s)",
    )


def tracking_from_args(args: argparse.Namespace) -> TrackerParams | None:
    """The tracker's parameters from the flags, or None with ``--tracking off``; a bad value is a UserError."""
    if args.tracking == "off":
        return None
    if args.track_colours not in ("on", "off"):
        raise UserError(f"--track-colours / GROWL_TRACK_COLOURS must be 'on' or 'off', got {args.track_colours!r}")
    params = TrackerParams() if args.track_colours == "on" else TrackerParams().without_colours()
    try:
        return replace(
            params,
            min_hits=args.min_hits,
            max_age_s=args.max_age_s,
            publish_coasting_s=args.publish_coasting_s,
            orientation_time_constant_s=args.facing_time_constant_s,
            fuse_heading=args.fuse_heading == "on",
            reid_max_distance_m=args.reid_max_distance_m,
            gallery_keep_s=args.gallery_keep_s,
        )
    except ValueError as exc:
        raise UserError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from services.orientation.service import run_orientation

    return run_orientation(
        keys_from_args(args),
        settings_from_args(args),
        args.model,
        args.mode,
        args.depth_buffer,
        args.threads,
        camera_pose_from_args(args),
        args.runtime,
        tracking_from_args(args),
    )
