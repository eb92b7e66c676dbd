"""``python -m services.grouper [serve]``: run the grouper service.

Flags have environment overrides: ``--method`` (GROWL_METHOD), ``--model`` (GROWL_GROUPER_MODEL),
plus the shared ``--namespace/--robot/--connect/...`` (common/runtime/service_args.py).
"""

from __future__ import annotations

import argparse
import os

from common.runtime.service import setup_logging
from common.runtime.service_args import add_service_arguments, keys_from_args
from common.runtime.zenoh_config import settings_from_args
from services.grouper.cli.common_args import parse_settings
from services.grouper.methods import method_names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from services.grouper.service import default_method

    parser.add_argument(
        "--method",
        default=os.environ.get("GROWL_METHOD", default_method()),
        choices=method_names(),
        help="grouping method (env GROWL_METHOD; default %(default)s)",
    )
    parser.add_argument(
        "--model",
        default=os.environ.get("GROWL_GROUPER_MODEL"),
        help="model file for learned methods (env GROWL_GROUPER_MODEL; default: the bundled one)",
    )
    parser.add_argument(
        "--set", dest="settings", action="append", default=[], metavar="KEY=VALUE", help="method parameter, repeatable"
    )
    parser.add_argument("--history", type=int, default=100, help="results kept for ?last=N queries (default %(default)s)")
    add_service_arguments(parser)


def run(args: argparse.Namespace) -> int:
    setup_logging(args.log_level)
    from services.grouper.service import run_grouper

    return run_grouper(
        keys_from_args(args), settings_from_args(args), args.method, parse_settings(args.settings), args.model, args.history
    )
