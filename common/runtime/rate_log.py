"""Logging that cannot flood: at most one line per category per interval, with a suppressed count."""

from __future__ import annotations

import logging
import threading
import time


class RateLimitedLog:
    def __init__(self, logger: logging.Logger, interval_s: float = 5.0) -> None:
        self.logger = logger
        self.interval_s = interval_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self._lock = threading.Lock()

    def log(self, level: int, category: str, message: str) -> bool:
        """Log ``message`` unless ``category`` was logged less than ``interval_s`` ago; True if logged."""
        now = time.monotonic()
        with self._lock:
            last = self._last.get(category)
            if last is not None and now - last < self.interval_s:
                self._suppressed[category] = self._suppressed.get(category, 0) + 1
                return False
            self._last[category] = now
            suppressed = self._suppressed.pop(category, 0)
        if suppressed:
            message = f"{message} ({suppressed} similar suppressed in the last {self.interval_s:g} s)"
        self.logger.log(level, message)
        return True

    def warning(self, category: str, message: str) -> bool:
        return self.log(logging.WARNING, category, message)

    def info(self, category: str, message: str) -> bool:
        return self.log(logging.INFO, category, message)
