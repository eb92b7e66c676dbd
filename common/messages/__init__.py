"""Wire payloads exchanged by the services: one module per payload, each with ``SCHEMA``,
``VERSION``, a dataclass, ``encode(msg) -> bytes`` and ``decode(bytes) -> msg``.

``decode`` raises ``MessageError`` (a ``ValueError``) naming the schema and field when a payload is
malformed, truncated or of another schema/version. See docs/PROTOCOL.md for the wire format.
"""

from common.messages import camera_frame, detections, groups, people, service_info
from common.messages.codec import MessageError, peek_schema

ENCODINGS = {
    m.SCHEMA: f"application/msgpack;{m.SCHEMA}.v{m.VERSION}" for m in (camera_frame, detections, people, groups, service_info)
}

__all__ = ["ENCODINGS", "MessageError", "camera_frame", "detections", "groups", "peek_schema", "people", "service_info"]
