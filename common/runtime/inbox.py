"""Bounded, latest-only input queues fed by Zenoh subscriber callbacks.

Each key gets a deque of ``capacity`` payloads. A new sample pushes out the oldest unprocessed
one, which is counted as *dropped*: a slow stage skips frames instead of building a backlog.
Services keep a few (3) and process only the newest valid one (``ServiceRuntime.latest_valid``),
so a malformed payload cannot push out the last valid input. The callback only copies the bytes and
appends (no decoding, no Zenoh calls); the service's worker loop takes items with ``wait``.
"""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import zenoh


@dataclass(frozen=True)
class Item:
    key: str  # the subscription key (the one passed to ``add``), not the sample's concrete key
    data: bytes
    received_ns: int
    encoding: str = ""  # the sample's Zenoh encoding, e.g. ``application/cdr;sensor_msgs/msg/Image``


class Inbox:
    def __init__(self, on_receive: Callable[[], None] | None = None, on_drop: Callable[[], None] | None = None) -> None:
        self._queues: dict[str, collections.deque[Item]] = {}
        self._order: list[str] = []
        self._capacity: dict[str, int] = {}
        self._cond = threading.Condition()
        self._on_receive = on_receive
        self._on_drop = on_drop

    def add(self, key: str, capacity: int = 1) -> Callable[[zenoh.Sample], None]:
        """Register ``key``; returns the callback to hand to ``declare_subscriber``."""
        if capacity < 1:
            raise ValueError(f"inbox capacity must be >= 1, got {capacity}")
        self._queues[key] = collections.deque()
        self._order.append(key)
        self._capacity[key] = capacity

        def on_sample(sample: zenoh.Sample) -> None:
            self.push(key, sample.payload.to_bytes(), str(sample.encoding))

        return on_sample

    def push(self, key: str, data: bytes, encoding: str = "") -> None:
        item = Item(key, data, time.time_ns(), encoding)
        with self._cond:
            q = self._queues[key]
            if len(q) >= self._capacity[key]:
                q.popleft()
                if self._on_drop:
                    self._on_drop()
            q.append(item)
            if self._on_receive:
                self._on_receive()
            self._cond.notify()

    def wait(self, timeout: float) -> list[Item]:
        """Everything queued now, in key registration order (oldest first per key); waits up to
        ``timeout`` seconds for something to arrive. An empty list means nothing came."""
        with self._cond:
            if not any(self._queues.values()):
                self._cond.wait(timeout)
            out: list[Item] = []
            for key in self._order:
                q = self._queues[key]
                out.extend(q)
                q.clear()
            return out

    def wake(self) -> None:
        with self._cond:
            self._cond.notify_all()
