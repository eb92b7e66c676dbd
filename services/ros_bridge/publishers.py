"""Declared Zenoh publishers of CDR samples, one per key, each with its ``application/cdr;<type>`` encoding.

``ServiceRuntime.publisher`` declares publishers for the product's msgpack schemas; the adapter's
keys are only known once a robot's first payload comes (``ros/{robot}/...``), so they are declared
here on first use and kept: at most ``max_keys`` of them (robots x topics), the robots being bounded
by the runner's ``KeyedInbox`` already. A key declared with another encoding is a bug, said by name.
"""

from __future__ import annotations

from typing import Any


class CdrPublishers:
    def __init__(self, session: Any, max_keys: int) -> None:
        self.session = session
        self.max_keys = max_keys
        self._publishers: dict[str, tuple[str, Any]] = {}

    def put(self, key: str, encoding: str, data: bytes) -> None:
        """Publish ``data`` on ``key`` (declaring its publisher with ``encoding`` the first time)."""
        entry = self._publishers.get(key)
        if entry is None:
            entry = self._publishers[key] = (encoding, self._declare(key, encoding))
        declared, publisher = entry
        if declared != encoding:
            raise RuntimeError(f"{key}: publisher declared with encoding {declared!r}, asked to put {encoding!r}")
        publisher.put(data)

    def _declare(self, key: str, encoding: str) -> Any:
        import zenoh

        if len(self._publishers) >= self.max_keys:
            raise RuntimeError(f"{key}: more than {self.max_keys} ROS keys to publish (robots x topics); not declared")
        return self.session.declare_publisher(
            key, encoding=zenoh.Encoding(encoding), congestion_control=zenoh.CongestionControl.DROP, priority=zenoh.Priority.DATA
        )

    def keys(self) -> list[str]:
        return list(self._publishers)

    def undeclare(self) -> None:
        for _, publisher in self._publishers.values():
            publisher.undeclare()
        self._publishers.clear()
