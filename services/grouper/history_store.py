"""``HistoryStore``: the grouper's query history in a small file, so a restart keeps ``?last=N``.

Without it a grouper restarted by its supervisor (or systemd) answers ``no groups yet`` until new
people arrive, and ``?last=10`` stays short for a second or more. The store writes the history at
most once per ``interval_s`` (and at a clean stop), so a crash loses at most that much.

The file is one msgpack map ``{"schema": "growl.groups_history", "v": 1, "robot", "saved_ns",
"items": [groups payload bytes, oldest first]}``, written to a temporary file in the same folder
and renamed over the old one (``os.replace`` is atomic), so a reader never sees half a file. Its
size is bounded: only the newest payloads that fit in ``max_bytes`` are written, and a file over
``max_bytes`` plus the framing is not read at all. A file that is unreadable, corrupt, of another
schema or another robot, or holds a payload that is not a valid ``growl.groups`` of this robot is
reported (a warning naming the file and the reason) and ignored: the grouper starts empty, never
crashes on it, and overwrites it with its next save.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

import msgpack

if TYPE_CHECKING:
    from services.grouper.history import GroupsHistory

SCHEMA = "growl.groups_history"
VERSION = 1
FRAMING_BYTES = 64 * 1024  # envelope and per-item msgpack headers on top of the payload bytes

log = logging.getLogger("growl.grouper")


class HistoryFileError(ValueError):
    """Why a history file was not loaded (reported, never raised out of ``load``)."""


class HistoryStore:
    def __init__(
        self, path: Path, robot: str, max_bytes: int, interval_s: float = 1.0, logger: logging.Logger | None = None
    ) -> None:
        self.path = Path(path)
        self.robot = robot
        self.max_bytes = max_bytes
        self.interval_s = interval_s
        self.log = logger or log
        self._last_save = float("-inf")
        self.saves = 0

    def due(self) -> bool:
        """True when the last save is at least ``interval_s`` old."""
        return time.monotonic() - self._last_save >= self.interval_s

    def save(self, items: list[bytes]) -> None:
        """Write the newest ``items`` that fit in ``max_bytes``, atomically; an OS error is reported
        (the service goes on without its copy on disk)."""
        self._last_save = time.monotonic()
        kept: list[bytes] = []
        total = 0
        for payload in reversed(items):
            if total + len(payload) > self.max_bytes:
                break
            kept.append(payload)
            total += len(payload)
        kept.reverse()
        data = msgpack.packb(
            {"schema": SCHEMA, "v": VERSION, "robot": self.robot, "saved_ns": time.time_ns(), "items": kept},
            use_bin_type=True,
        )
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_bytes(data)
            os.replace(tmp, self.path)
            self.saves += 1
        except OSError as exc:
            self.log.warning("grouper: could not save the query history to %s: %s", self.path, exc)
            with contextlib.suppress(OSError):  # the folder itself may be what failed
                tmp.unlink(missing_ok=True)

    def load(self) -> list[bytes]:
        """The payloads of the file, oldest first; an empty list (and a warning saying why) when
        there is no usable file."""
        try:
            items = self._read()
        except FileNotFoundError:
            return []
        except (OSError, HistoryFileError) as exc:
            self.log.warning("grouper: ignoring the history file %s: %s", self.path, exc)
            return []
        self.log.info("grouper: %d results reloaded from %s", len(items), self.path)
        return items

    def _read(self) -> list[bytes]:
        from common.messages import MessageError, groups

        size = self.path.stat().st_size
        if size > self.max_bytes + FRAMING_BYTES:
            raise HistoryFileError(f"{size} bytes > limit {self.max_bytes + FRAMING_BYTES}")
        try:
            obj = msgpack.unpackb(self.path.read_bytes(), raw=False)
        except (ValueError, msgpack.UnpackException) as exc:  # ExtraData and FormatError are ValueErrors
            raise HistoryFileError(f"not a msgpack file ({type(exc).__name__}: {exc})") from None
        if not isinstance(obj, dict) or obj.get("schema") != SCHEMA:
            got = obj.get("schema") if isinstance(obj, dict) else type(obj).__name__
            raise HistoryFileError(f"schema {got!r}, expected {SCHEMA!r}")
        if type(obj.get("v")) is not int or obj["v"] != VERSION:
            raise HistoryFileError(f"version {obj.get('v')!r}, expected {VERSION}")
        if obj.get("robot") != self.robot:
            raise HistoryFileError(f"written for robot {obj.get('robot')!r}, this grouper serves {self.robot!r}")
        items = obj.get("items")
        if not isinstance(items, list) or not all(isinstance(p, bytes) for p in items):
            raise HistoryFileError("items must be a list of groups payloads (bin)")
        for index, payload in enumerate(items):
            try:
                msg = groups.decode(payload)
            except MessageError as exc:
                raise HistoryFileError(f"items[{index}]: {exc}") from None
            if msg.robot != self.robot:
                raise HistoryFileError(f"items[{index}]: groups of robot {msg.robot!r}, not {self.robot!r}")
        return list(items)


def history_path(folder: Path, robot: str) -> Path:
    """The history file of ``robot`` in ``folder`` (the run folder of deploy/start.sh)."""
    return Path(folder) / f"grouper-{robot}.history"


def robot_history(
    robot: str, capacity: int, folder: Path | None, max_bytes: int | None = None, logger: logging.Logger | None = None
) -> GroupsHistory:
    """The query history of ``robot``: kept in ``folder`` (reloaded now) when a folder is given,
    in memory only otherwise."""
    from services.grouper.history import HISTORY_MAX_BYTES, GroupsHistory

    limit = HISTORY_MAX_BYTES if max_bytes is None else max_bytes
    store = None if folder is None else HistoryStore(history_path(folder, robot), robot, limit, logger=logger)
    return GroupsHistory(capacity, limit, store)
