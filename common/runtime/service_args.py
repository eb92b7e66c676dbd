"""Command-line flags every service shares (namespace, robot, logging, Zenoh), with env overrides."""

from __future__ import annotations

import argparse
import os

from common.keys import DEFAULT_NAMESPACE, DEFAULT_ROBOT, Keys
from common.runtime.zenoh_config import add_zenoh_arguments


def add_service_arguments(parser: argparse.ArgumentParser, default_mode: str = "peer") -> None:
    parser.add_argument("--namespace", default=os.environ.get("GROWL_NS", DEFAULT_NAMESPACE),
                        help="key namespace (env GROWL_NS; default %(default)s)")
    parser.add_argument("--robot", default=os.environ.get("GROWL_ROBOT", DEFAULT_ROBOT),
                        help="robot id used in every key (env GROWL_ROBOT; default %(default)s)")
    parser.add_argument("--log-level", default=os.environ.get("GROWL_LOG_LEVEL", "INFO"),
                        choices=("DEBUG", "INFO", "WARNING", "ERROR"), help="(env GROWL_LOG_LEVEL; default %(default)s)")
    add_zenoh_arguments(parser, default_mode)


def keys_from_args(args: argparse.Namespace) -> Keys:
    return Keys(args.namespace, args.robot)
