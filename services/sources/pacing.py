"""Publishing helpers shared by the sources: a fixed-rate clock, a stop event wired to the signals,
and a source publisher that waits for its first subscriber."""

from __future__ import annotations

import logging
import signal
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
    ``.matching``; docs/ZENOH.md §4)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not stop.is_set():
        if publisher.matching_status.matching:
            return True
        time.sleep(0.02)
    return False


def stop_on_signals() -> threading.Event:
    """An event set by SIGTERM or SIGINT, so a source ends its loop and closes its session cleanly."""
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def declare_source_publisher(
    session: Any, key: str, schema: str, wait_s: float, stop: threading.Event, log: logging.Logger
) -> Any:
    """A publisher for ``schema`` payloads on ``key`` that drops under congestion (a source must never
    block on a slow consumer); waits up to ``wait_s`` for a subscriber so the first frames are not lost."""
    import zenoh

    from common.messages import ENCODINGS

    pub = session.declare_publisher(
        key, encoding=zenoh.Encoding(ENCODINGS[schema]), congestion_control=zenoh.CongestionControl.DROP
    )
    if not wait_for_subscriber(pub, wait_s, stop):
        log.warning("no subscriber on %s after %.0f s; sending anyway", key, wait_s)
    return pub
