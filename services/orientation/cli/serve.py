"""``python -m services.orientation [serve]``: run the orientation service.

``--model`` (env GROWL_ORIENTATION_MODEL; default the bundled model under models/orientation/),
``--mode metric|normalised`` (env GROWL_PLACEMENT_MODE), ``--runtime torch|cv2`` (env
GROWL_ORIENTATION_RUNTIME: the network in torch, or its ONNX export beside the weights in ``cv2.dnn``,
about half the time per crop, see docs/RESULTS.md), plus the shared flags.
"""

from __future__ import annotations

import argparse
import os

from common.runtime.service import setup_logging
from common.runtime.service_args import add_camera_pose_arguments, add_service_arguments, camera_pose_from_args, keys_from_args
from common.runtime.zenoh_config import settings_from_args

RUNTIMES = ("torch", "cv2")  # as services.orientation.estimator.RUNTIMES, without importing torch to parse flags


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
    add_camera_pose_arguments(parser)
    add_service_arguments(parser)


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
    )
