"""Publishing helpers shared by the sources: a fixed-rate clock and waiting for a subscriber."""

from __future__ import annotations

import threading
import time
from typing import Any


class Pacer:
    """Ticks at ``rate_hz`` without drift; ``wait()`` returns False once ``stop`` is set."""

    def __init__(self, rate_hz: float, stop: threading.Event) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate must be > 0 frames/s, got {rate_hz}")
        self.period = 1.0 / rate_hz
        self.stop = stop
        self._next = time.monotonic()

    def wait(self) -> bool:
        self._next += self.period
        delay = self._next - time.monotonic()
        if delay < -self.period:  # fell behind (slow encode): restart the schedule, do not burst
            self._next = time.monotonic()
            delay = 0.0
        return not self.stop.wait(max(0.0, delay))


def wait_for_subscriber(publisher: Any, timeout_s: float, stop: threading.Event) -> bool:
    """True once someone subscribes to ``publisher``'s key (``matching_status`` is an object, so read
    ``.matching``; ZENOH.md §2.4)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not stop.is_set():
        if publisher.matching_status.matching:
            return True
        time.sleep(0.02)
    return False
