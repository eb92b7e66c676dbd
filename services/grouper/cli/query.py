"""``python -m services.grouper query [--json] [--robot R] [--last N]``: get ``groups/**`` and print it.

Exit status 0 when at least one groups payload came back, 1 when none did (no grouper running, or
it has no result yet: the reason is printed), 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from common.runtime.zenoh_config import DEFAULT_ROUTER, ZenohSettings, add_security_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", default="*", help="robot id, or * for every robot (default %(default)s)")
    parser.add_argument("--last", type=int, default=None, help="the N most recent payloads of --robot (needs one robot)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of one line per payload")
    parser.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for replies (default %(default)s)")
    parser.add_argument(
        "--connect",
        default=os.environ.get("GROWL_CONNECT", DEFAULT_ROUTER),
        help="router endpoint(s), comma separated (env GROWL_CONNECT; default %(default)s)",
    )
    add_security_arguments(parser)  # a role folder: TLS endpoints, certificate and password


def run(args: argparse.Namespace) -> int:
    from services.grouper.client import GroupsClient, format_groups, groups_to_dict

    if args.last is not None and args.robot in ("*", "**"):
        raise ValueError("--last needs one --robot (history is per robot)")
    connect = tuple(e.strip() for e in args.connect.split(",") if e.strip())
    try:
        client = GroupsClient(settings=ZenohSettings(mode="client", connect=connect, security=args.security))
    except ConnectionError as exc:
        sys.stderr.write(f"query: {exc}\n")
        return 1
    with client:
        result = (
            client.history(args.robot, args.last, args.timeout)
            if args.last is not None
            else client.latest(args.robot, args.timeout)
        )
    if args.json:
        print(json.dumps({"groups": [groups_to_dict(g) for g in result.groups], "errors": result.errors}, indent=1))
    else:
        for g in result.groups:
            print(format_groups(g))
        for err in result.errors:
            print(f"error: {err}", file=sys.stderr)
        if not result.groups and not result.errors:
            print("no reply: is a grouper running and connected to this router?", file=sys.stderr)
    return 0 if result.groups else 1
