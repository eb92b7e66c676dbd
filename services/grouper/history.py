"""The grouper's recent results, served to queries on ``groups/<robot>``.

Selector parameters: ``last=N`` (1 <= N <= capacity) returns the N most recent payloads, oldest
first; no parameter returns the latest. Anything else is an error with a reason (the service answers
it with ``reply_err``). Zenoh-internal parameters (names starting with ``_``) are ignored.
"""

from __future__ import annotations

import collections
import threading
from collections.abc import Iterable

DEFAULT_CAPACITY = 100


class QueryError(ValueError):
    """A groups query the grouper cannot answer; the message is sent back as ``reply_err``."""


class GroupsHistory:
    def __init__(self, capacity: int = DEFAULT_CAPACITY) -> None:
        if capacity < 1:
            raise ValueError(f"history capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self._items: collections.deque[bytes] = collections.deque(maxlen=capacity)
        self._lock = threading.Lock()

    def add(self, payload: bytes) -> None:
        with self._lock:
            self._items.append(payload)

    def last(self, n: int) -> list[bytes]:
        with self._lock:
            return list(self._items)[-n:]

    def __len__(self) -> int:
        return len(self._items)


def parse_query(params: Iterable[tuple[str, str]], capacity: int = DEFAULT_CAPACITY) -> int:
    """How many payloads a query asks for; ``QueryError`` says what is wrong with it."""
    last = 1
    for key, value in params:
        if key.startswith("_"):
            continue
        if key != "last":
            raise QueryError(f"unknown query parameter {key!r} (supported: last=N, 1 <= N <= {capacity})")
        try:
            last = int(value)
        except ValueError:
            raise QueryError(f"last must be an integer, got {value!r}") from None
        if not 1 <= last <= capacity:
            raise QueryError(f"last must be between 1 and {capacity}, got {last}")
    return last
