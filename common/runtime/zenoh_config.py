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
``--security DIR``     ``GROWL_SECURITY``          none (a role folder: TLS, mTLS, password)
=====================  ==========================  ==========================================

With ``--security`` (a folder written by ``python -m common.security init``) every link is TLS with
a certificate of the deployment's private CA on both sides, the client also logs in with its role's
password, and a router enforces the role policy (common/security/policy.py). Endpoints must then be
``tls/HOST:PORT``, and a service asked to be a ``peer`` runs as a ``client`` instead: a peer listener
would let traffic bypass the router's checks, and a router does not forward between peers without
listeners (tried here: 0 of 10 samples arrived), so with security every process is the router's client.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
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
    security: str | None = None  # a role folder of common.security; None: plain TCP (loopback use)
    namespace: str | None = None  # a router's access-control namespace (default: the keys' default)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"zenoh mode must be one of {MODES}, got {self.mode!r}")
        for ep in (*self.connect, *(self.listen or ())):
            if "/" not in ep:
                raise ValueError(f"zenoh endpoint {ep!r} must look like tcp/HOST:PORT")
            if self.security and not ep.startswith("tls/"):
                raise ValueError(f"zenoh endpoint {ep!r}: with --security every endpoint must be tls/HOST:PORT")


def endpoint_host(endpoint: str) -> str:
    """The host of ``proto/HOST:PORT[?..][#..]`` (brackets of an IPv6 address removed)."""
    address = endpoint.partition("/")[2].split("#", 1)[0].split("?", 1)[0]
    host = address.rsplit(":", 1)[0] if ":" in address else address
    return host.strip("[]")


def is_loopback_endpoint(endpoint: str) -> bool:
    """Whether ``endpoint`` listens on or dials this host only (127.0.0.0/8, ::1, localhost)."""
    import ipaddress

    host = endpoint_host(endpoint)
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def add_security_arguments(parser: argparse.ArgumentParser | argparse._ArgumentGroup, env: str = "GROWL_SECURITY") -> None:
    """``--security DIR`` (env ``env``): the role folder this process runs as. The router reads its
    own variable (``GROWL_ROUTER_SECURITY``), so one environment file can hold both the router's
    folder and the robot services' folder."""
    parser.add_argument(
        "--security",
        default=os.environ.get(env) or None,
        metavar="DIR",
        help="role folder from `python -m common.security init` (TLS + mTLS + password; endpoints tls/...) "
        f"(env {env}; default: none, plain TCP)",
    )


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
    add_security_arguments(g)


def settings_from_args(args: argparse.Namespace) -> ZenohSettings:
    extra = []
    for item in args.cfg or []:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--cfg expects KEY:JSON5VALUE, got {item!r}")
        extra.append((key, value))
    listen = _split(args.listen) if args.listen else None
    return ZenohSettings(
        mode=args.zenoh_mode,
        connect=_split(args.connect),
        listen=listen,
        config_file=args.zenoh_config,
        extra=tuple(extra),
        security=getattr(args, "security", None),
    )


def max_message_bytes() -> int:
    """The largest Zenoh message a session accepts: the largest payload ``common.messages.limits`` allows
    (a camera frame) plus room for Zenoh's own framing."""
    from common.messages.limits import LIMITS

    return LIMITS.payload_bytes("") + 64 * 1024  # an unknown schema's limit is the largest of all


def build_config(settings: ZenohSettings) -> zenoh.Config:
    """The ``zenoh.Config`` for ``settings`` (zenoh imported here so tools without it stay light)."""
    import zenoh

    cfg = zenoh.Config.from_file(settings.config_file) if settings.config_file else zenoh.Config()

    def put(path: str, value: object) -> None:
        cfg.insert_json5(path, json.dumps(value))  # insert_json5 takes JSON5 *text*

    mode = "client" if settings.security and settings.mode == "peer" else settings.mode
    put("mode", mode)
    put("scouting/multicast/enabled", False)
    put("transport/shared_memory/transport_optimization/messages", ["put"])
    # Zenoh itself would take a message of up to 1 GiB and copy it before our decoders could refuse it:
    # a message over the largest payload the protocol allows is dropped on receipt, and the link stays up.
    put("transport/link/rx/max_message_size", max_message_bytes())
    if settings.mode == "router":
        put("listen/endpoints", list(settings.listen or (DEFAULT_ROUTER,)))
        put("connect/endpoints", list(settings.connect))
    else:
        put("connect/endpoints", list(settings.connect))
        listen = settings.listen if settings.listen is not None else (("tcp/127.0.0.1:0",) if mode == "peer" else ())
        put("listen/endpoints", list(listen))
    if settings.security:
        apply_security(put, settings)
    for path, value in settings.extra:
        try:
            cfg.insert_json5(path, value)
        except Exception as exc:
            raise ValueError(f"--cfg {path}:{value}: {exc}") from None
    return cfg


def apply_security(put: Callable[[str, object], None], settings: ZenohSettings) -> None:
    """TLS with mutual certificates on every link; a client's user/password; a router's password
    dictionary and role policy."""
    from common.keys import DEFAULT_NAMESPACE
    from common.security.policy import access_control
    from common.security.roles import load_role_folder

    assert settings.security is not None
    role = load_role_folder(settings.security)
    if role.is_router != (settings.mode == "router"):
        what = "the router's folder" if role.is_router else f"the {role.role} role's folder"
        raise ValueError(
            f"--security {role.path} is {what}; a {settings.mode} needs "
            + ("a client role's" if role.is_router else "the router's")
        )
    put("transport/link/tls/root_ca_certificate", str(role.ca))
    put("transport/link/tls/enable_mtls", True)
    if role.is_router:
        put("transport/link/tls/listen_certificate", str(role.cert))
        put("transport/link/tls/listen_private_key", str(role.key))
        put("transport/auth/usrpwd/dictionary_file", str(role.usrpwd))
        put("access_control", access_control(settings.namespace or DEFAULT_NAMESPACE))
    else:
        put("transport/link/tls/connect_certificate", str(role.cert))
        put("transport/link/tls/connect_private_key", str(role.key))
        put("transport/auth/usrpwd/user", role.user)
        put("transport/auth/usrpwd/password", role.password)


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
                hint = (
                    f" (secured: is the router listening on TLS, and is {settings.security} a folder of the same deployment?)"
                    if settings.security
                    else ""
                )
                raise ConnectionError(
                    f"could not open a zenoh {settings.mode} session to {', '.join(settings.connect)}: {exc}{hint}"
                ) from None
            time.sleep(0.1)
