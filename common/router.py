"""A Zenoh router in Python: ``python -m common.router [--listen tcp/127.0.0.1:7447] [--security DIR]``.

No zenohd binary is available from the registries we can install from; a Python process in
``mode: router`` routes just as well (docs/ZENOH.md §3). Multicast scouting is off, so only processes
given this endpoint find it. Prints ``router listening on ...`` once the session is open, which
scripts can wait for.

Off the loopback it must be secured: with ``--security DIR`` (env ``GROWL_ROUTER_SECURITY``: the
router's folder from ``python -m common.security init``) it listens on ``tls/...`` only, accepts only
clients with a certificate of the deployment's CA and a valid password, and enforces the role policy
of common/security/policy.py.
A non-loopback listener without TLS is refused unless ``--insecure`` is given, which warns.

Stops within 2 s of SIGTERM/SIGINT: the session is closed on a helper thread with a deadline and the
process then leaves with ``os._exit``, so no interpreter-exit finaliser can keep it alive.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading

from common.keys import DEFAULT_NAMESPACE
from common.runtime.zenoh_config import DEFAULT_ROUTER, ZenohSettings, add_security_arguments, build_config, is_loopback_endpoint

CLOSE_DEADLINE_S = 1.5  # what is left of the 2 s stop budget for closing the session


def exposed_without_tls(listen: tuple[str, ...]) -> list[str]:
    """The listen endpoints that reach beyond this host and are not TLS."""
    return [ep for ep in listen if not ep.startswith("tls/") and not is_loopback_endpoint(ep)]


def close_within(session: object, deadline_s: float) -> bool:
    """Close ``session`` on a daemon thread; ``False`` if that took longer than ``deadline_s``."""
    closer = threading.Thread(target=session.close, name="router-close", daemon=True)  # type: ignore[attr-defined]
    closer.start()
    closer.join(deadline_s)
    return not closer.is_alive()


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
    parser.add_argument(
        "--namespace",
        default=os.environ.get("GROWL_NS", DEFAULT_NAMESPACE),
        help="key namespace the access-control policy covers, with --security (env GROWL_NS; default %(default)s)",
    )
    add_security_arguments(parser, env="GROWL_ROUTER_SECURITY")  # GROWL_SECURITY is the robot services' role
    parser.add_argument(
        "--insecure",
        action="store_true",
        default=os.environ.get("GROWL_ROUTER_INSECURE", "") == "1",
        help="allow a plain-TCP listener on a non-loopback address: anyone who reaches it may read and publish "
        "everything (env GROWL_ROUTER_INSECURE=1)",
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
    exposed = exposed_without_tls(listen)
    if exposed and not args.insecure:
        parser.error(
            f"refusing to listen on {', '.join(exposed)} without TLS: anyone on that network could read the camera and "
            "publish fake people or groups. Create certificates (python -m common.security init) and use "
            "--security DIR with tls/ endpoints, or listen on 127.0.0.1, or pass --insecure to accept the risk"
        )
    if exposed:
        sys.stderr.write(
            f"python -m common.router: WARNING: --insecure: listening on {', '.join(exposed)} without TLS, "
            "authentication or access control; anyone who reaches it can read the camera and publish fake data\n"
        )
    try:
        settings = ZenohSettings(
            mode="router", connect=connect, listen=listen, extra=tuple(extra), security=args.security, namespace=args.namespace
        )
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
    secured = f" (TLS + mTLS + passwords + access control for namespace {args.namespace})" if args.security else ""
    print(f"router listening on {', '.join(listen)}{secured}", flush=True)
    while not stop.wait(0.5):
        pass
    if not close_within(session, CLOSE_DEADLINE_S):
        sys.stderr.write(f"python -m common.router: the session did not close within {CLOSE_DEADLINE_S} s; leaving anyway\n")
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # skip interpreter-exit finalisers of the Zenoh objects (zenoh-python#434)
