"""A Zenoh router in Python: ``python -m common.router [--listen tcp/127.0.0.1:7447]``.

No zenohd binary is available from the registries we can install from; a Python process in
``mode: router`` routes just as well (docs/ZENOH.md §3). Multicast scouting is off, so only processes
given this endpoint find it. Stops cleanly on SIGTERM/SIGINT. Prints ``router listening on ...``
once the session is open, which scripts can wait for.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading

from common.runtime.zenoh_config import DEFAULT_ROUTER, ZenohSettings, build_config


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m common.router", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--listen",
        default=os.environ.get("GROWL_ROUTER_LISTEN", DEFAULT_ROUTER),
        help="endpoints to listen on, comma separated (env GROWL_ROUTER_LISTEN; default %(default)s)",
    )
    parser.add_argument(
        "--connect",
        default=os.environ.get("GROWL_ROUTER_CONNECT", ""),
        help="other routers to connect to, e.g. the robot's router from a laptop router",
    )
    parser.add_argument("--cfg", action="append", default=[], metavar="KEY:JSON5", help="any Zenoh config path (repeatable)")
    args = parser.parse_args(argv)
    listen = tuple(e.strip() for e in args.listen.split(",") if e.strip())
    connect = tuple(e.strip() for e in args.connect.split(",") if e.strip())
    extra = []
    for item in args.cfg:
        key, sep, value = item.partition(":")
        if not sep:
            parser.error(f"--cfg expects KEY:JSON5VALUE, got {item!r}")
        extra.append((key, value))
    try:
        settings = ZenohSettings(mode="router", connect=connect, listen=listen, extra=tuple(extra))
        import zenoh

        cfg = build_config(settings)
        if connect:  # a laptop router bridging to a robot router: do not broker peers twice (rmw_zenoh#341)
            cfg.insert_json5("routing/router/peers_failover_brokering", json.dumps(False))
        session = zenoh.open(cfg)
    except Exception as exc:
        sys.stderr.write(f"python -m common.router: error: cannot start the router on {', '.join(listen)}: {exc}\n")
        return 2
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    print(f"router listening on {', '.join(listen)}", flush=True)
    while not stop.wait(0.5):
        pass
    session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
