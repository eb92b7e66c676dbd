"""The grouper's recent results, served to queries on ``groups/<robot>``.

Selector parameters: ``last=N`` (1 <= N <= capacity) returns the N most recent payloads, oldest
first; no parameter returns the latest. Anything else is an error with a reason (the service answers
it with ``reply_err``). Zenoh-internal parameters (names starting with ``_``) are ignored.

The history is bounded twice, by count (``capacity``) and by bytes (``max_bytes``, default
``HISTORY_MAX_BYTES``): a few huge payloads must not hold hundreds of MB that every ``?last=N``
would send again. The newest payload is always kept, even alone over the byte bound, because a
``?last=1`` answering an older frame than the one just published would be wrong; the payload size
limits of ``common/messages/limits.py`` bound that one payload. An optional ``HistoryStore``
(history_store.py) keeps a copy on disk so a restarted grouper answers ``?last=N`` at once.
"""

from __future__ import annotations

import collections
import threading
from collections.abc import Iterable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from services.grouper.history_store import HistoryStore

DEFAULT_CAPACITY = 100
HISTORY_MAX_BYTES = 4 * 1024 * 1024  # 100 payloads of ~40 KB (a 60-person frame with its pair matrix)


class QueryError(ValueError):
    """A groups query the grouper cannot answer; the message is sent back as ``reply_err``."""


class GroupsHistory:
    def __init__(
        self, capacity: int = DEFAULT_CAPACITY, max_bytes: int = HISTORY_MAX_BYTES, store: HistoryStore | None = None
    ) -> None:
        if capacity < 1:
            raise ValueError(f"history capacity must be >= 1, got {capacity}")
        if max_bytes < 1:
            raise ValueError(f"history max_bytes must be >= 1, got {max_bytes}")
        self.capacity = capacity
        self.max_bytes = max_bytes
        self.store = store
        self._items: collections.deque[bytes] = collections.deque()
        self._nbytes = 0
        self._lock = threading.Lock()
        if store is not None:
            for payload in store.load():
                self._append(payload)

    def _append(self, payload: bytes) -> None:
        """Append and evict the oldest until both bounds hold (the newest always stays)."""
        self._items.append(payload)
        self._nbytes += len(payload)
        while len(self._items) > self.capacity or (self._nbytes > self.max_bytes and len(self._items) > 1):
            self._nbytes -= len(self._items.popleft())

    def add(self, payload: bytes) -> None:
        with self._lock:
            self._append(payload)
            snapshot = list(self._items) if self.store is not None and self.store.due() else None
        if snapshot is not None and self.store is not None:
            self.store.save(snapshot)

    def flush(self) -> None:
        """Write the store now (at a clean stop), whatever its save interval says."""
        if self.store is not None:
            with self._lock:
                snapshot = list(self._items)
            self.store.save(snapshot)

    def last(self, n: int) -> list[bytes]:
        with self._lock:
            return list(self._items)[-n:]

    @property
    def nbytes(self) -> int:
        """Bytes of payload held now."""
        return self._nbytes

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
