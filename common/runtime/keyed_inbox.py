"""``KeyedInbox``: one latest-only queue per concrete key, for a service that serves many robots.

A grouper serving every robot subscribes to ``<ns>/*/people``; with the plain ``Inbox`` all robots
would share one latest-only queue, so a frame from one robot would push out another robot's frame
and only the newest of all would be processed. Here each concrete key (one per robot) has its own
queue of ``capacity`` items: one robot's burst drops only its own older frames. ``wait`` hands out
the items of one key at a time, keys in the order they became ready (first come, first served, so
no robot waits for two turns of another), which keeps each robot's latency bounded by one pass over
the robots that have input.

The number of keys is bounded (``max_keys``): a sample on one more key is refused and reported
through ``on_refused`` (the service counts and logs it), so a publisher inventing robot ids cannot
grow memory without limit. Like ``Inbox`` the subscriber callback only copies bytes and appends.

``last_key`` is the key of the items the last ``wait`` returned: the consumer's decoder reads it to
refuse a payload that claims to come from another robot than its key's (``StepLoop`` hands the
decoder bytes only). Only the one consumer thread calls ``wait``, so it is that thread's own value.
"""

from __future__ import annotations

import collections
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from common.runtime.inbox import Inbox, Item

if TYPE_CHECKING:
    import zenoh

DEFAULT_MAX_KEYS = 64


class KeyedInbox(Inbox):
    """Drop-in ``Inbox`` whose items carry the sample's concrete key and are queued per key."""

    def __init__(
        self,
        on_receive: Callable[[], None] | None = None,
        on_drop: Callable[[], None] | None = None,
        on_refused: Callable[[Item, str], None] | None = None,
        max_keys: int = DEFAULT_MAX_KEYS,
    ) -> None:
        super().__init__(on_receive, on_drop)
        if max_keys < 1:
            raise ValueError(f"max_keys must be >= 1, got {max_keys}")
        self.max_keys = max_keys
        self._on_refused = on_refused
        self._subscription_capacity: dict[str, int] = {}
        self._ready: collections.deque[str] = collections.deque()  # keys with queued items, oldest first
        self.last_key: str | None = None

    def add(self, key: str, capacity: int = 1) -> Callable[[zenoh.Sample], None]:
        """Register the subscription ``key`` (may hold wildcards); every concrete key it delivers
        gets its own queue of ``capacity``. Returns the callback for ``declare_subscriber``."""
        if capacity < 1:
            raise ValueError(f"inbox capacity must be >= 1, got {capacity}")
        self._subscription_capacity[key] = capacity

        def on_sample(sample: zenoh.Sample) -> None:
            self.push_keyed(key, str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding))

        return on_sample

    def push(self, key: str, data: bytes, encoding: str = "") -> None:
        """A sample on the concrete subscription ``key`` itself."""
        self.push_keyed(key, key, data, encoding)

    def push_keyed(self, subscription: str, key: str, data: bytes, encoding: str = "") -> None:
        """Queue ``data`` that arrived on the concrete ``key`` through ``subscription``."""
        item = Item(key, data, time.time_ns(), encoding)
        refused = None
        with self._cond:
            if self._on_receive:
                self._on_receive()
            queue = self._queues.get(key)
            if queue is None:
                if len(self._queues) >= self.max_keys:
                    refused = f"more than {self.max_keys} keys under {', '.join(self._subscription_capacity)}: {key} refused"
                else:
                    queue = self._queues[key] = collections.deque()
                    self._capacity[key] = self._subscription_capacity[subscription]
            if queue is not None:
                if not queue:
                    self._ready.append(key)
                elif len(queue) >= self._capacity[key]:
                    queue.popleft()
                    if self._on_drop:
                        self._on_drop()
                queue.append(item)
                self._cond.notify()
        if refused is not None and self._on_refused:
            self._on_refused(item, refused)

    def wait(self, timeout: float) -> list[Item]:
        """The queued items (oldest first) of the key that has waited longest; waits up to
        ``timeout`` seconds for one. An empty list means nothing came."""
        with self._cond:
            if not self._ready:
                self._cond.wait(timeout)
            if not self._ready:
                return []
            self.last_key = self._ready.popleft()
            queue = self._queues[self.last_key]
            out = list(queue)
            queue.clear()
            return out

    def keys(self) -> list[str]:
        """The concrete keys seen so far, in order of first arrival."""
        with self._cond:
            return list(self._queues)
