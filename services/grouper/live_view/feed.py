"""The Zenoh side of the live view: subscriptions to every robot's groups and to the chosen robots'
camera frames, and one worker thread that decodes them into the ``ViewState``.

``groups/*`` is small (a few KB per payload) and tells the page which robots publish, so it is read for
every robot. A camera frame is large (a raw 640x480 depth image is 600 KB), so a camera subscription
is declared only for a robot a page asks for, at most ``MAX_CAMERAS`` of them (the oldest asked-for
is undeclared when one more is wanted). Under the secure split's viewer role the router does not
forward camera keys at all: the subscription then simply receives nothing and the page says so.

The Zenoh callbacks only copy the bytes into a bounded ``Inbox`` (as every service does); the worker
decodes, so a slow or malformed payload never holds up Zenoh. A payload that does not decode is
counted in the state (shown on the page) and logged at most every few seconds; it stops nothing.
"""

from __future__ import annotations

import collections
import logging
import threading
from typing import Any

from common.keys import GROUPS_PREFIX, Keys
from common.messages import groups as groups_msg
from common.messages.codec import MessageError
from common.runtime.inbox import Inbox, Item
from common.runtime.rate_log import RateLimitedLog
from services.grouper.live_view.camera_image import camera_image
from services.grouper.live_view.view_state import ViewState

MAX_CAMERAS = 4
GROUPS_QUEUE = 64  # many robots' payloads may arrive together; each robot needs only its newest
CAMERA_QUEUE = 8

log = logging.getLogger("growl.view")


class ViewFeed:
    def __init__(self, session: Any, namespace: str, state: ViewState) -> None:
        self.session = session
        self.namespace = namespace
        self.state = state
        self.inbox = Inbox()
        # camera items are drained before groups items in each batch: a frame then pairs with its groups
        self._camera_cb = self.inbox.add("camera", CAMERA_QUEUE)
        self._groups_cb = self.inbox.add("groups", GROUPS_QUEUE)
        self._cameras: collections.OrderedDict[str, Any] = collections.OrderedDict()  # robot -> subscriber
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._rate_log = RateLimitedLog(log)
        self._groups_sub = session.declare_subscriber(f"{GROUPS_PREFIX}/*", self._groups_cb)
        self._worker = threading.Thread(target=self._run, name="view-feed", daemon=True)
        self._worker.start()

    def want_camera(self, robot: str) -> None:
        """Subscribe to ``robot``'s camera frames unless already subscribed (``ValueError`` for an id
        that is not a key chunk)."""
        key = Keys(self.namespace, robot).camera_frame
        with self._lock:
            if robot in self._cameras:
                self._cameras.move_to_end(robot)
                return
            self._cameras[robot] = self.session.declare_subscriber(key, self._camera_cb)
            while len(self._cameras) > MAX_CAMERAS:
                _, sub = self._cameras.popitem(last=False)
                sub.undeclare()
        log.info("subscribed to %s", key)

    def handle(self, item: Item) -> None:
        """Decode one payload into the state; a bad one is counted and logged, never raised."""
        try:
            if item.key == "camera":
                self.state.add_image(camera_image(item.data))
            else:
                self.state.add_groups(groups_msg.decode(item.data), item.received_ns)
        except (MessageError, ValueError) as exc:  # ValueError: a camera the camera model refuses
            self.state.count_bad(item.key, f"{item.key}: {exc}")
            self._rate_log.warning(item.key, f"skipped a bad {item.key} payload: {exc}")
        except Exception as exc:  # a payload no check foresaw must not end the feed either
            self.state.count_bad(item.key, f"{item.key}: {type(exc).__name__}: {exc}")
            self._rate_log.warning(item.key, f"skipped a {item.key} payload that failed unexpectedly: {exc!r}")

    def _run(self) -> None:
        while not self._stop.is_set():
            for item in self.inbox.wait(0.5):
                self.handle(item)

    def close(self) -> None:
        self._stop.set()
        self.inbox.wake()
        self._worker.join(2)
        with self._lock:
            for sub in self._cameras.values():
                sub.undeclare()
            self._cameras.clear()
        self._groups_sub.undeclare()
