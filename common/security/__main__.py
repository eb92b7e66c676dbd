"""``python -m common.security init --out DIR --hosts 127.0.0.1,robot.local``: create a private CA
and the folders of the router, robot, grouper and viewer roles (common/security/roles.py).

Copy ``DIR/router`` and ``DIR/robot`` to the robot, ``DIR/grouper`` (and ``DIR/viewer`` for
read-only tools) to the laptop; point ``GROWL_SECURITY`` (or ``--security``) of each process at its
role's folder. ``DIR/ca`` stays with whoever may add hosts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from common.security.deployment import ALWAYS_HOSTS, create_deployment
from common.security.roles import SecurityError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m common.security", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    init = sub.add_parser("init", help="create the CA, certificates and passwords of every role")
    init.add_argument("--out", required=True, type=Path, help="folder to write (one sub-folder per role)")
    init.add_argument(
        "--hosts",
        default="",
        help="comma-separated host names / IP addresses of the router, as clients dial it "
        f"({', '.join(ALWAYS_HOSTS)} always added)",
    )
    init.add_argument("--days", type=int, default=825, help="validity of the role certificates in days (default %(default)s)")
    init.add_argument("--force", action="store_true", help="replace an existing CA in --out")
    args = parser.parse_args(argv)
    hosts = tuple(h.strip() for h in args.hosts.split(",") if h.strip())
    try:
        folders = create_deployment(args.out, hosts, force=args.force, days=args.days)
    except (FileExistsError, ValueError, SecurityError) as exc:
        print(f"python -m common.security: error: {exc}", file=sys.stderr)
        return 2
    for role, folder in folders.items():
        print(f"{role:8s} {folder}")
    print("copy router/ and robot/ to the robot, grouper/ (and viewer/) to the laptop; set GROWL_SECURITY=<role folder>")
    return 0


if __name__ == "__main__":
    sys.exit(main())
