"""What the view server holds, bounded whatever arrives: per robot the latest groups payload (with the
camera image of its seq), the last few camera images by seq, when each last arrived, and counters.

One ``ViewState`` is shared by the Zenoh worker (``add_groups``, ``add_image``, ``count_bad``) and the
HTTP threads (``wait_newer``, ``image``, ``status``); a condition variable wakes every waiting stream
when a payload arrives, so a page is sent a new frame as soon as its payload is in, never on a timer.

Memory: at most ``max_robots`` robots (the one not heard from for longest is forgotten first), each
with at most ``images_kept`` JPEGs (about 50 KB each at 640x480) and one latest view.
"""

from __future__ import annotations

import collections
import json
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from common.messages.groups import Groups
from services.grouper.live_view.camera_image import CameraImage
from services.grouper.live_view.view_event import IMAGE_MODES, view_event

IMAGES_KEPT = 8  # 0.8 s of frames at 10 fps: a groups payload arrives well within that of its frame
MAX_ROBOTS = 32


@dataclass
class LatestView:
    """The newest groups payload of one robot; ``version`` grows with every payload of any robot."""

    version: int
    groups: Groups
    image: CameraImage | None
    received_ns: int
    _json: dict[str, str] = field(default_factory=dict)  # image mode -> the serialised event

    def event_json(self, image_mode: str) -> str:
        """The event as JSON text, built once per image mode however many pages are open."""
        text = self._json.get(image_mode)
        if text is None:
            text = json.dumps(view_event(self.groups, self.image, self.received_ns, image_mode), separators=(",", ":"))
            self._json[image_mode] = text
        return text


@dataclass
class RobotRecord:
    images: collections.OrderedDict[int, CameraImage] = field(default_factory=collections.OrderedDict)
    latest: LatestView | None = None
    groups_received: int = 0
    images_received: int = 0
    unpaired: int = 0  # groups payloads whose camera image was not (or no longer) here
    last_groups: float | None = None  # monotonic
    last_image: float | None = None
    last_heard: float = 0.0


class ViewState:
    def __init__(self, images_kept: int = IMAGES_KEPT, max_robots: int = MAX_ROBOTS) -> None:
        if images_kept < 1 or max_robots < 1:
            raise ValueError("images_kept and max_robots must be >= 1")
        self.images_kept = images_kept
        self.max_robots = max_robots
        self._robots: collections.OrderedDict[str, RobotRecord] = collections.OrderedDict()
        self._bad: dict[str, int] = {"groups": 0, "camera": 0}
        self._last_error = ""
        self._reencoded = 0
        self._version = 0
        self._closed = False
        self._cond = threading.Condition()
        self.started = time.monotonic()

    # -- writers (the Zenoh worker) ----------------------------------------------------------------
    def _record(self, robot: str) -> RobotRecord:
        rec = self._robots.get(robot)
        if rec is None:
            rec = self._robots[robot] = RobotRecord()
            while len(self._robots) > self.max_robots:
                self._robots.popitem(last=False)
        self._robots.move_to_end(robot)
        rec.last_heard = time.monotonic()
        return rec

    def add_image(self, image: CameraImage) -> None:
        with self._cond:
            rec = self._record(image.robot)
            rec.images[image.seq] = image
            rec.images.move_to_end(image.seq)
            while len(rec.images) > self.images_kept:
                rec.images.popitem(last=False)
            rec.images_received += 1
            rec.last_image = time.monotonic()
            self._reencoded += int(image.reencoded)

    def add_groups(self, groups: Groups, received_ns: int) -> None:
        with self._cond:
            rec = self._record(groups.robot)
            image = rec.images.get(groups.seq)
            rec.unpaired += int(image is None and bool(rec.images))
            self._version += 1
            rec.latest = LatestView(self._version, groups, image, received_ns)
            rec.groups_received += 1
            rec.last_groups = time.monotonic()
            self._cond.notify_all()

    def count_bad(self, kind: str, error: str) -> None:
        """A payload that could not be read: counted by kind (``groups`` or ``camera``), the last error kept."""
        with self._cond:
            self._bad[kind] = self._bad.get(kind, 0) + 1
            self._last_error = error[:300]

    def close(self) -> None:
        """Wake every waiting stream for good (the server is stopping)."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    # -- readers (the HTTP threads) ----------------------------------------------------------------
    @property
    def closed(self) -> bool:
        return self._closed

    def wait_newer(self, robot: str, after_version: int, timeout_s: float) -> LatestView | None:
        """The latest view of ``robot`` if it is newer than ``after_version``, waiting up to ``timeout_s``
        for one; None when none came (or the state was closed). A slow page skips to the newest."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not self._closed:
                rec = self._robots.get(robot)
                if rec is not None and rec.latest is not None and rec.latest.version > after_version:
                    return rec.latest
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)
            return None

    def image(self, robot: str, seq: int) -> CameraImage | None:
        with self._cond:
            rec = self._robots.get(robot)
            return None if rec is None else rec.images.get(seq)

    def robots(self) -> list[str]:
        """Robots that published groups (those with only camera frames are not offered to the page)."""
        with self._cond:
            return sorted(r for r, rec in self._robots.items() if rec.latest is not None)

    def status(self, robot: str, stale_s: float) -> dict[str, Any]:
        """The status line's figures for ``robot``: seconds since its last groups payload and camera
        image (None: never), counts, the bad payloads (all robots) and the last error."""
        now = time.monotonic()
        with self._cond:
            rec = self._robots.get(robot)

            def age(t: float | None) -> float | None:
                return None if t is None else round(now - t, 3)

            return {
                "robot": robot,
                "robots": sorted(r for r, x in self._robots.items() if x.latest is not None),
                "groups_age_s": age(rec.last_groups) if rec else None,
                "camera_age_s": age(rec.last_image) if rec else None,
                "groups_received": rec.groups_received if rec else 0,
                "images_received": rec.images_received if rec else 0,
                "unpaired": rec.unpaired if rec else 0,
                "bad_payloads": dict(self._bad),
                "reencoded_images": self._reencoded,
                "last_error": self._last_error,
                "stale_s": stale_s,
                "uptime_s": round(now - self.started, 3),
                "image_modes": list(IMAGE_MODES),
            }
