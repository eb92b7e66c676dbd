"""The ROS 2 camera input's Zenoh runner: bridged RGB-D topics in, ``<ns>/<robot>/camera/rgbd`` out.

A thin loop around ``RosCameraStep`` (ros_camera_step.py) inside a ``ServiceRuntime`` named
``ros-camera``: liveliness, the info queryable, once-a-second stats and the signal handling are the
services'. The subscriber callbacks only copy the bytes and the sample's encoding into a bounded
queue per key (the runtime's ``Inbox``); the worker decodes, pairs, converts and publishes in order.

Every message of each topic is used (the pairer needs both streams), so each key's queue holds
``QUEUE`` samples: a worker that falls behind drops the oldest (counted as ``dropped``) rather
than lagging further. Besides the six counters every service has (``rejected``: bad samples,
``unmatched``: unpaired frames and frames that waited for a camera info), the stats carry the
step's own counters by name (``paired``, ``unpaired_depth``, ``unpaired_colour``,
``waiting_for_info``, ``wrong_type``, ``bad_sample``, ``bad_encoding``, ``bad_info``, ``bad_frame``...).
"""

from __future__ import annotations

import collections
import logging
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from common.keys import Keys
from common.messages import camera_frame
from common.ros.types import RosMessageError
from common.runtime.service import ServiceRuntime
from common.runtime.zenoh_config import ZenohSettings
from services.sources.ros_camera_step import RosCameraStep, RosCameraTopics

if TYPE_CHECKING:
    pass

log = logging.getLogger("growl.ros-camera")
SERVICE = "ros-camera"
QUEUE = 8  # samples queued per key: a few frames of a 30 fps camera
UNMATCHED = ("unpaired_depth", "unpaired_colour", "waiting_for_info")


class CounterSync:
    """Copies the step's counters into the runtime's (by difference, under the runtime's lock) and
    reports the unmatched ones with why."""

    def __init__(self, rt: ServiceRuntime, step: RosCameraStep) -> None:
        self.rt = rt
        self.step = step
        self.synced: collections.Counter[str] = collections.Counter()
        for name in step.counters:
            rt.counters.setdefault(name, 0)

    def __call__(self) -> None:
        now = self.step.counters
        for name, value in now.items():
            delta = value - self.synced[name]
            if delta <= 0:
                continue
            self.rt.count(name, delta)
            self.synced[name] = value
            if name in UNMATCHED:
                for _ in range(delta):
                    self.rt.unmatched(self._why(name, value))

    def _why(self, name: str, total: int) -> str:
        topics, gap_ms = self.step.topics, self.step.pairer.max_gap_ns / 1e6
        if name == "waiting_for_info":
            return f"{total} frame(s) came before any camera info on {topics.info}: is the driver publishing it under that key?"
        if name == "unpaired_depth":
            return (
                f"{total} depth image(s) on {topics.depth} had no colour image within {gap_ms:g} ms on {topics.colour} "
                "(is the colour topic bridged and stamped like the depth? --no-colour for depth only)"
            )
        return f"{total} colour image(s) on {topics.colour} had no depth image within {gap_ms:g} ms on {topics.depth}"


def serve(rt: ServiceRuntime, step: RosCameraStep, publish: Callable[[bytes], Any], wait_s: float = 0.5) -> None:
    """Feed every queued sample to the step and publish what it completes, until the runtime stops.
    A refused sample or frame is counted and logged (rate-limited) and the loop goes on."""
    sync = CounterSync(rt, step)
    while rt.running:
        for item in rt.inbox.wait(wait_s):
            try:
                fed = step.feed(item.key, item.data, item.encoding)
            except Exception as exc:  # a converter bug a hostile sample found: refuse it, keep serving
                rt.reject(item, exc)
                continue
            for error in fed.errors:
                rt.reject(item, _unprefixed(error, item.key))
            for _, payload in fed.payloads:
                rt.count("processed")
                try:
                    publish(payload)
                except Exception as exc:
                    rt.reject(item, exc)
                    continue
                rt.published()
        sync()


def _unprefixed(error: Exception, key: str) -> Exception:
    """The error without a leading ``<key>: `` (``reject`` names the key itself)."""
    text, prefix = str(error), f"{key}: "
    return RosMessageError(text[len(prefix) :]) if text.startswith(prefix) else error


def run_ros_camera(
    keys: Keys, settings: ZenohSettings, topics: RosCameraTopics, *, height_m: float, pitch_rad: float, **step_options: Any
) -> int:
    """Run until SIGTERM/SIGINT. ``step_options``: ``source``, ``max_gap_ns``, ``buffer``, ``depth_format``
    (see ``RosCameraStep``)."""
    step = RosCameraStep(topics, robot=keys.robot, height_m=height_m, pitch_rad=pitch_rad, **step_options)
    config: dict[str, Any] = {
        "depth_topic": topics.depth,
        "colour_topic": topics.colour,
        "colour_type": topics.colour_type,
        "info_topic": topics.info,
        "camera.height_m": step.height_m,
        "camera.pitch_rad": step.pitch_rad,
        "max_gap_ms": step.pairer.max_gap_ns / 1e6,
        **{k: v for k, v in step_options.items() if k != "max_gap_ns"},
    }
    with ServiceRuntime(SERVICE, keys, settings, config, logger=log) as rt:
        for key in (topics.info, topics.depth, topics.colour):  # info first: a set needs it when it completes
            if key is not None:
                rt.subscribe(key, capacity=QUEUE)
        pub = rt.publisher(keys.camera_frame, camera_frame.SCHEMA)
        rt.ready({"id": SERVICE, "sha256": "", "source": step.source})
        what = f"colour {topics.colour} ({topics.colour_type.rsplit('/', 1)[-1]})" if topics.colour else "no colour"
        log.info("ROS 2 camera: depth %s, %s, info %s -> %s", topics.depth, what, topics.info, keys.camera_frame)
        serve(rt, step, pub.put)
    return 0
