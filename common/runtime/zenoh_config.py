"""Build the Zenoh config every process uses: explicit endpoints, multicast scouting off.

Defaults (docs/PROTOCOL.md, Connecting): services are ``peer`` processes connecting to
the router on ``tcp/127.0.0.1:7447`` and listening on loopback only; tools are ``client``s. Queries
and replies stay off shared memory (upstream zenoh#2628: SHM replies can be dropped under CPU
stalls). Every setting has a flag and an environment override:

=====================  ==========================  ==========================================
flag                   environment                 default
=====================  ==========================  ==========================================
``--connect``          ``GROWL_CONNECT``           ``tcp/127.0.0.1:7447`` (comma separated)
``--listen``           ``GROWL_LISTEN``            peer: ``tcp/127.0.0.1:0``; client: none
``--zenoh-mode``       ``GROWL_ZENOH_MODE``        ``peer`` for services, ``client`` for tools
``--zenoh-config``     ``GROWL_ZENOH_CONFIG``      none (a JSON5 file applied first)
``--cfg KEY:JSON5``    (repeatable)                none (any Zenoh config path)
=====================  ==========================  ==========================================
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import zenoh

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
MODES = ("peer", "client", "router")


@dataclass(frozen=True)
class ZenohSettings:
    mode: str = "peer"
    connect: tuple[str, ...] = (DEFAULT_ROUTER,)
    listen: tuple[str, ...] | None = None  # None -> loopback port 0 for peers, nothing for clients
    config_file: str | None = None
    extra: tuple[tuple[str, str], ...] = field(default_factory=tuple)  # (path, JSON5 value)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"zenoh mode must be one of {MODES}, got {self.mode!r}")
        for ep in (*self.connect, *(self.listen or ())):
            if "/" not in ep:
                raise ValueError(f"zenoh endpoint {ep!r} must look like tcp/HOST:PORT")


def _split(value: str | None) -> tuple[str, ...]:
    return tuple(v.strip() for v in (value or "").split(",") if v.strip())


def add_zenoh_arguments(parser: argparse.ArgumentParser, default_mode: str = "peer") -> None:
    g = parser.add_argument_group("zenoh")
    g.add_argument(
        "--connect",
        default=os.environ.get("GROWL_CONNECT", DEFAULT_ROUTER),
        help="endpoints to connect to, comma separated (env GROWL_CONNECT; default %(default)s)",
    )
    g.add_argument(
        "--listen",
        default=os.environ.get("GROWL_LISTEN"),
        help="endpoints to listen on, comma separated (env GROWL_LISTEN; default: loopback port 0 for peers)",
    )
    g.add_argument(
        "--zenoh-mode",
        dest="zenoh_mode",
        default=os.environ.get("GROWL_ZENOH_MODE", default_mode),
        choices=MODES,
        help="zenoh session mode (env GROWL_ZENOH_MODE; default %(default)s)",
    )
    g.add_argument(
        "--zenoh-config",
        default=os.environ.get("GROWL_ZENOH_CONFIG"),
        help="a Zenoh JSON5 config file applied before the flags (env GROWL_ZENOH_CONFIG)",
    )
    g.add_argument(
        "--cfg",
        action="append",
        default=[],
        metavar="KEY:JSON5",
        help="set any Zenoh config path, e.g. --cfg 'transport/link/tx/lease:30000' (repeatable)",
    )


def settings_from_args(args: argparse.Namespace) -> ZenohSettings:
    extra = []
    for item in args.cfg or []:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--cfg expects KEY:JSON5VALUE, got {item!r}")
        extra.append((key, value))
    listen = _split(args.listen) if args.listen else None
    return ZenohSettings(
        mode=args.zenoh_mode, connect=_split(args.connect), listen=listen, config_file=args.zenoh_config, extra=tuple(extra)
    )


def build_config(settings: ZenohSettings) -> zenoh.Config:
    """The ``zenoh.Config`` for ``settings`` (zenoh imported here so tools without it stay light)."""
    import zenoh

    cfg = zenoh.Config.from_file(settings.config_file) if settings.config_file else zenoh.Config()

    def put(path: str, value: object) -> None:
        cfg.insert_json5(path, json.dumps(value))  # insert_json5 takes JSON5 *text*

    put("mode", settings.mode)
    put("scouting/multicast/enabled", False)
    put("transport/shared_memory/transport_optimization/messages", ["put"])
    if settings.mode == "router":
        put("listen/endpoints", list(settings.listen or (DEFAULT_ROUTER,)))
        put("connect/endpoints", list(settings.connect))
    else:
        put("connect/endpoints", list(settings.connect))
        listen = settings.listen if settings.listen is not None else (("tcp/127.0.0.1:0",) if settings.mode == "peer" else ())
        put("listen/endpoints", list(listen))
    for path, value in settings.extra:
        try:
            cfg.insert_json5(path, value)
        except Exception as exc:
            raise ValueError(f"--cfg {path}:{value}: {exc}") from None
    return cfg


def open_session(settings: ZenohSettings, timeout_s: float = 10.0) -> zenoh.Session:
    """Open a session; a client retries until ``timeout_s`` because it fails at once if the router
    is not up yet (peers retry by themselves)."""
    import zenoh

    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return zenoh.open(build_config(settings))
        except zenoh.ZError as exc:
            if time.monotonic() > deadline:
                raise ConnectionError(
                    f"could not open a zenoh {settings.mode} session to {', '.join(settings.connect)}: {exc}"
                ) from None
            time.sleep(0.1)
