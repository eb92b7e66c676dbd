"""``growl.service_info`` v1: what a running service is and how it is doing.

Answered by each service's info queryable ``<ns>/<robot>/info/<service>`` and published once a
second on ``<ns>/<robot>/stats/<service>`` (same payload, so one decoder serves both).

Fields: ``schema``, ``v`` (1), ``service`` (``detector`` | ``orientation`` | ``grouper``), ``robot``,
``namespace``, ``incarnation`` (``"<pid>@<host>:<started_ns>"``), ``pid``, ``host``, ``started_ns``,
``now_ns``, ``model`` (map: ``id``, ``sha256`` and any further str/number details, e.g. backend
name), ``versions`` (map name -> version string: python, eclipse-zenoh, numpy, msgpack, torch, opencv,
growl-groups), ``counters`` (map: ``received``, ``processed``, ``published``, ``dropped`` (inputs
overwritten before they were processed, latest-only queues), ``rejected`` (malformed payloads),
``unmatched`` (inputs without a partner, e.g. detections without their depth frame), then any counters
of the service's own, e.g. the ROS camera input's ``paired``), ``status``
(``"ok"`` or why nothing is being published), ``last_rejection`` (str | nil), ``config`` (map of the
service's settings, str/number/bool values).
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any

from common.messages import codec
from common.messages.codec import MessageError
from common.messages.limits import LIMITS

SCHEMA = "growl.service_info"
VERSION = 1
COUNTERS = ("received", "processed", "published", "dropped", "rejected", "unmatched")


@dataclass(frozen=True)
class ServiceInfo:
    service: str
    robot: str
    namespace: str
    incarnation: str
    pid: int
    host: str
    started_ns: int
    now_ns: int
    model: dict[str, Any]
    versions: dict[str, str]
    counters: dict[str, int]
    status: str = "ok"
    last_rejection: str | None = None
    config: dict[str, Any] = dc_field(default_factory=dict)


def _scalar_map(value: Any, where: str) -> dict[str, Any]:
    m = codec.as_map(value, where, LIMITS.info_entries)
    for k, v in m.items():
        codec.as_str(k, f"{where} key")
        if v is not None and not isinstance(v, (str, int, float, bool)):
            raise MessageError(f"{where}.{k}: must be a string, number, bool or nil, got {type(v).__name__}")
        if isinstance(v, str):
            codec.as_str(v, f"{where}.{k}", LIMITS.text_chars)
    return dict(m)


def encode(msg: ServiceInfo) -> bytes:
    return codec.pack(
        SCHEMA,
        VERSION,
        {
            "service": msg.service,
            "robot": msg.robot,
            "namespace": msg.namespace,
            "incarnation": msg.incarnation,
            "pid": int(msg.pid),
            "host": msg.host,
            "started_ns": int(msg.started_ns),
            "now_ns": int(msg.now_ns),
            "model": dict(msg.model),
            "versions": dict(msg.versions),
            # the six every service has, then any of a service's own (e.g. ros-camera's paired, unpaired_depth)
            "counters": {k: int(msg.counters.get(k, 0)) for k in COUNTERS}
            | {k: int(v) for k, v in msg.counters.items() if k not in COUNTERS},
            "status": msg.status,
            "last_rejection": msg.last_rejection,
            "config": dict(msg.config),
        },
    )


def decode(data: bytes) -> ServiceInfo:
    obj = codec.unpack(data, SCHEMA, VERSION)
    w = SCHEMA
    model = _scalar_map(codec.field(obj, "model", w), f"{w}.model")
    for k in ("id", "sha256"):
        codec.as_str(codec.field(model, k, f"{w}.model"), f"{w}.model.{k}")
    counters_m = codec.as_map(codec.field(obj, "counters", w), f"{w}.counters", LIMITS.info_entries)
    counters = {k: codec.as_int(codec.field(counters_m, k, f"{w}.counters"), f"{w}.counters.{k}", 0) for k in COUNTERS}
    for k, v in counters_m.items():  # a service's own counters, kept when they are counts
        if k not in counters and isinstance(k, str) and isinstance(v, int) and not isinstance(v, bool):
            counters[codec.as_id(k, f"{w}.counters key")] = codec.as_int(v, f"{w}.counters.{k}", 0)
    last = obj.get("last_rejection")
    return ServiceInfo(
        service=codec.as_id(codec.field(obj, "service", w), f"{w}.service"),
        robot=codec.as_id(codec.field(obj, "robot", w), f"{w}.robot"),
        namespace=codec.as_id(codec.field(obj, "namespace", w), f"{w}.namespace"),
        incarnation=codec.as_str(codec.field(obj, "incarnation", w), f"{w}.incarnation"),
        pid=codec.as_int(codec.field(obj, "pid", w), f"{w}.pid", 0),
        host=codec.as_str(codec.field(obj, "host", w), f"{w}.host"),
        started_ns=codec.as_int(codec.field(obj, "started_ns", w), f"{w}.started_ns", 0),
        now_ns=codec.as_int(codec.field(obj, "now_ns", w), f"{w}.now_ns", 0),
        model=model,
        versions=codec.as_str_map(codec.field(obj, "versions", w), f"{w}.versions"),
        counters=counters,
        status=codec.as_str(obj.get("status", "ok"), f"{w}.status", LIMITS.text_chars),
        last_rejection=None if last is None else codec.as_str(last, f"{w}.last_rejection", LIMITS.text_chars),
        config=_scalar_map(obj.get("config", {}), f"{w}.config"),
    )
