"""``python -m common.health [--wait SERVICES] [--timeout S] [--json]``: which services are up, and how they are doing.

Reads the liveliness tokens ``<ns>/<robot>/alive/*`` and each service's info queryable. With
``--wait detector,orientation,grouper`` it blocks until all of them are alive (liveliness, not
sleeps) or the timeout passes (exit status 1). Scripts use it to start the pipeline in order.

On a secured router pass any role's folder (``--security DIR`` or ``GROWL_SECURITY``, with a
``tls/`` ``--connect``): the policy lets only the services' own roles declare tokens and info
queryables, so what is listed here cannot be a client faking a service.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time

from common.keys import service_from_key
from common.runtime.service_args import add_service_arguments, keys_from_args
from common.runtime.zenoh_config import open_session, settings_from_args


def wait_alive(session, keys, services: set[str], timeout_s: float) -> set[str]:
    """Block until every service in ``services`` has its liveliness token, or ``timeout_s``; returns
    the set seen alive."""
    alive: set[str] = set()
    changed = threading.Event()
    lock = threading.Lock()

    def on_token(sample) -> None:
        import zenoh

        name = service_from_key(str(sample.key_expr))
        with lock:
            if sample.kind == zenoh.SampleKind.PUT:
                alive.add(name)
            else:
                alive.discard(name)
        changed.set()

    sub = session.liveliness().declare_subscriber(keys.alive_all, on_token, history=True)
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            with lock:
                if services <= alive:
                    return set(alive)
            left = deadline - time.monotonic()
            if left <= 0:
                with lock:
                    return set(alive)
            changed.wait(min(left, 0.2))
            changed.clear()
    finally:
        sub.undeclare()


def service_infos(session, keys, timeout_s: float = 2.0) -> dict:
    import zenoh

    from common.messages import MessageError, service_info

    out: dict[str, service_info.ServiceInfo | dict[str, str]] = {}
    for reply in session.get(keys.info_all, timeout=timeout_s, consolidation=zenoh.ConsolidationMode.NONE):
        if reply.ok is None:
            continue
        try:
            info = service_info.decode(reply.ok.payload.to_bytes())
        except MessageError as exc:
            out[str(reply.ok.key_expr)] = {"error": str(exc)}
            continue
        out[info.service] = info
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m common.health", description=__doc__.splitlines()[0])
    parser.add_argument("--wait", default="", help="comma-separated services to wait for (e.g. detector,orientation,grouper)")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds to wait (default %(default)s)")
    parser.add_argument("--json", action="store_true", help="print the service infos as JSON")
    add_service_arguments(parser, default_mode="client")
    args = parser.parse_args(argv)
    keys = keys_from_args(args)
    wanted = {s.strip() for s in args.wait.split(",") if s.strip()}
    try:
        session = open_session(settings_from_args(args), timeout_s=args.timeout)
    except (ConnectionError, ValueError) as exc:  # ValueError: a bad --security folder or endpoint
        print(f"health: {exc}", file=sys.stderr)
        return 1
    with session:
        if wanted:
            alive = wait_alive(session, keys, wanted, args.timeout)
        else:
            alive = {service_from_key(str(r.ok.key_expr)) for r in session.liveliness().get(keys.alive_all, timeout=1.0) if r.ok}
        infos = service_infos(session, keys)
    if args.json:
        print(json.dumps({name: (i if isinstance(i, dict) else i.__dict__) for name, i in infos.items()}, indent=1, default=str))
    else:
        for name in sorted(alive | set(infos)):
            i = infos.get(name)
            if i is None or isinstance(i, dict):
                print(f"{name}: alive, no info ({i})")
                continue
            c = i.counters
            print(
                f"{name}: {'alive' if name in alive else 'NOT alive'} pid {i.pid} model {i.model.get('id')} "
                f"sha256 {i.model.get('sha256', '')[:12] or '-'} | received {c['received']} processed {c['processed']} "
                f"published {c['published']} dropped {c['dropped']} rejected {c['rejected']} "
                f"unmatched {c['unmatched']} | {i.status}"
            )
    missing = wanted - alive
    if missing:
        print(f"health: not alive after {args.timeout:.0f} s: {', '.join(sorted(missing))}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
