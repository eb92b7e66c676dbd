"""Provenance carried by every derived payload: which service and model handled the frame, and when.

Each service appends one ``Stage`` to the ``trace`` list of its input and copies it into its
output, so a groups payload says which detector, orientation model and grouper produced it, from
which process incarnation, and how long each hop took (``received_ns`` -> ``published_ns``).
Wire form: ``{"service", "model_id", "sha256", "incarnation", "received_ns", "published_ns"}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from common.messages import codec
from common.messages.limits import LIMITS


@dataclass(frozen=True)
class Stage:
    service: str  # "detector" | "orientation" | "grouper" | a source name
    model_id: str
    sha256: str
    incarnation: str  # "<pid>@<host>:<start_ns>" of the process that did the work
    received_ns: int  # when the input arrived (ns since the epoch)
    published_ns: int  # when the output was handed to Zenoh


def encode_trace(trace: tuple[Stage, ...] | list[Stage]) -> list[dict[str, Any]]:
    return [
        {
            "service": s.service,
            "model_id": s.model_id,
            "sha256": s.sha256,
            "incarnation": s.incarnation,
            "received_ns": int(s.received_ns),
            "published_ns": int(s.published_ns),
        }
        for s in trace
    ]


def decode_trace(value: Any, where: str) -> tuple[Stage, ...]:
    out = []
    for i, item in enumerate(codec.as_list(value, where, LIMITS.trace_stages)):
        w = f"{where}[{i}]"
        m = codec.as_map(item, w)
        out.append(
            Stage(
                service=codec.as_id(codec.field(m, "service", w), f"{w}.service"),
                model_id=codec.as_str(codec.field(m, "model_id", w), f"{w}.model_id"),
                sha256=codec.as_id(codec.field(m, "sha256", w), f"{w}.sha256"),
                incarnation=codec.as_str(codec.field(m, "incarnation", w), f"{w}.incarnation"),
                received_ns=codec.as_int(codec.field(m, "received_ns", w), f"{w}.received_ns", 0),
                published_ns=codec.as_int(codec.field(m, "published_ns", w), f"{w}.published_ns", 0),
            )
        )
    return tuple(out)
