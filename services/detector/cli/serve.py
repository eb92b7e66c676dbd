"""``python -m services.detector [serve]``: run the detector service.

``--backend`` (env GROWL_DETECTOR_BACKEND, default ``depth``), ``--model`` (env GROWL_DETECTOR_MODEL,
for the ``onnx`` backend), ``--option KEY=VALUE`` for backend settings, ``--colour-signatures on|off``
(env GROWL_COLOUR_SIGNATURES, default on), plus the shared flags.
"""

from __future__ import annotations

import argparse
import json
import os

from common.cli import UserError
from common.runtime.service import setup_logging
from common.runtime.service_args import add_camera_pose_arguments, add_service_arguments, camera_pose_from_args, keys_from_args
from common.runtime.zenoh_config import settings_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from services.detector.backends import DEFAULT_BACKEND, backend_names

    parser.add_argument(
        "--backend",
        default=os.environ.get("GROWL_DETECTOR_BACKEND", DEFAULT_BACKEND),
        choices=backend_names(),
        help="detector backend (env GROWL_DETECTOR_BACKEND; default %(default)s)",
    )
    parser.add_argument(
        "--model",
        default=os.environ.get("GROWL_DETECTOR_MODEL"),
        help="model file for backends that load one, e.g. onnx (env GROWL_DETECTOR_MODEL)",
    )
    parser.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="backend option, value parsed as JSON when it can be (repeatable)",
    )
    parser.add_argument(
        "--colour-signatures",
        choices=("on", "off"),
        default=os.environ.get("GROWL_COLOUR_SIGNATURES", "on"),
        help="send each person's clothing colours with the detection, for the tracker's re-identification; "
        "off saves decoding the colour image with the depth backend (env GROWL_COLOUR_SIGNATURES; default %(default)s)",
    )
    add_camera_pose_arguments(parser)
    add_service_arguments(parser)


def parse_options(items: list[str]) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UserError(f"--option expects KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            out[key.strip()] = value
    return out


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from services.detector.service import run_detector

    if args.colour_signatures not in ("on", "off"):
        raise UserError(f"--colour-signatures / GROWL_COLOUR_SIGNATURES must be 'on' or 'off', got {args.colour_signatures!r}")
    options = parse_options(args.option)
    if args.model:
        options["model"] = args.model
    return run_detector(
        keys_from_args(args),
        settings_from_args(args),
        args.backend,
        options,
        camera_pose_from_args(args),
        colour_signatures=args.colour_signatures == "on",
    )
