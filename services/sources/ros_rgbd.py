"""ROS 2 RGB-D messages -> ``growl.camera_frame``: pairing by stamp and conversion (no Zenoh here).

A ROS 2 RGB-D driver publishes depth, colour and the camera info as three topics. ``RgbdPairer``
takes the decoded messages one at a time, in arrival order per topic, and hands back the paired
sets once each pairing is decided; ``frame_from_ros`` turns one set into the product's camera frame.

Pairing rules:

* A depth image is paired with the colour image whose header stamp is nearest, if it is within
  ``max_gap_ns``. The choice is made once no later colour image can be nearer: the colour stream
  has reached the depth image's stamp, or the next colour image, at least one colour period (the
  shortest recent stamp step) after the last, would be farther. So it is the nearest one, not the
  first that fits, and a pair waits for one more colour frame only when the stamps say it must.
  Colour images older than the chosen one are dropped: a later depth image cannot be nearer to them.
* The camera info is latched: the latest one applies to every later pair. Until one arrives, paired
  frames are counted as ``waiting_for_info`` and nothing is emitted.
* Each topic keeps at most ``buffer`` waiting messages; one pushed out, or one that can provably
  never pair (the other stream is already ``max_gap_ns`` past it), counts as ``unpaired_depth`` or
  ``unpaired_colour``.
* A stamp that goes back in one topic (a bag played again, a driver restart, a clock jump) empties
  both buffers (their messages count as unpaired) and counts ``stamp_reset``; a repeated stamp is
  dropped and counted as ``duplicate_depth`` or ``duplicate_colour``.
* ``need_colour=False``: every depth image is emitted at once, without colour; colour images pushed
  anyway are counted as ``colour_ignored``.

Conversions (``common/ros/images.py``): depth ``16UC1``/``mono16`` (mm) or ``32FC1`` (m) -> (H, W)
uint16 mm; colour ``rgb8``/``bgr8`` (``rgba8``, ``bgra8``, ``mono8`` too) or a JPEG/PNG
``CompressedImage`` -> (H, W, 3) uint8 RGB. Depth and colour must have the same size (depth
registered, i.e. aligned, to the colour camera) and the camera info must be the depth image's.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from common.messages.camera_frame import CameraFrame, decode_camera
from common.messages.codec import MessageError, as_stamp
from common.messages.limits import LIMITS
from common.ros.images import colour_to_rgb, compressed_to_rgb, depth_to_mm, intrinsics_from_camera_info
from common.ros.types import RosMessageError, stamp_ns_of

DEFAULT_MAX_GAP_NS = 20_000_000  # 20 ms: under half the period of a 30 fps camera, so the nearest is unique
PERIOD_WINDOW = 8  # colour stamp steps the period estimate looks at (its shortest one)
COMPRESSED_TYPE = "sensor_msgs/msg/CompressedImage"
COUNTER_NAMES = (
    "paired",  # depth + colour sets emitted
    "depth_only",  # depth images emitted without colour (need_colour=False)
    "unpaired_depth",  # depth images no colour image came near enough (or pushed out of the buffer)
    "unpaired_colour",  # colour images no depth image took
    "waiting_for_info",  # sets decided before any camera info arrived (not emitted)
    "stamp_reset",  # a stamp went back in one topic: buffers emptied
    "duplicate_depth",
    "duplicate_colour",
    "colour_ignored",  # colour pushed while need_colour=False
)


@dataclass(frozen=True)
class RgbdSet:
    """One paired frame: the depth ``sensor_msgs/msg/Image`` (16UC1/mono16 mm or 32FC1 m), the
    colour ``Image`` (rgb8/bgr8) or ``CompressedImage``, or None (depth only), and the latched
    ``CameraInfo`` (of the depth image)."""

    depth: Any
    colour: Any | None
    info: Any


def message_stamp_ns(msg: Any) -> int:
    """The header stamp of a ROS message in ns since the epoch."""
    return stamp_ns_of(msg.header.stamp)


class RgbdPairer:
    """Pairs depth and colour images by header stamp and attaches the latest camera info.

    Each ``push_*`` returns the sets it decided (zero, one or a few), oldest first; ``counters``
    says what happened to every message that was not emitted (see the module docstring).
    """

    def __init__(self, max_gap_ns: int = DEFAULT_MAX_GAP_NS, need_colour: bool = True, buffer: int = 8) -> None:
        if max_gap_ns < 0:
            raise ValueError(f"max_gap_ns must be >= 0, got {max_gap_ns}")
        if buffer < 1:
            raise ValueError(f"buffer must be >= 1 message per topic, got {buffer}")
        self.max_gap_ns = int(max_gap_ns)
        self.need_colour = need_colour
        self.buffer = int(buffer)
        self.counters: dict[str, int] = dict.fromkeys(COUNTER_NAMES, 0)
        self.info: Any | None = None
        # (stamp_ns, message), in arrival order (= stamp order, see _accept)
        self._depth: collections.deque[tuple[int, Any]] = collections.deque()
        self._colour: collections.deque[tuple[int, Any]] = collections.deque()
        self._last_depth_ns: int | None = None
        self._last_colour_ns: int | None = None
        self._colour_steps: collections.deque[int] = collections.deque(maxlen=PERIOD_WINDOW)  # recent stamp steps

    # -- inputs ------------------------------------------------------------------------------
    def push_info(self, msg: Any) -> list[RgbdSet]:
        """Latch ``msg`` as the camera info of every later set. Emits nothing itself."""
        self.info = msg
        return []

    def push_depth(self, msg: Any) -> list[RgbdSet]:
        stamp = message_stamp_ns(msg)
        if not self.need_colour:
            if self._last_depth_ns is not None and stamp == self._last_depth_ns:
                self.counters["duplicate_depth"] += 1
                return []
            self._last_depth_ns = stamp
            return self._emit([RgbdSet(msg, None, self.info)], "depth_only")
        if not self._accept(stamp, "depth"):
            return []
        self._depth.append((stamp, msg))
        self._last_depth_ns = stamp
        return self._decide()

    def push_colour(self, msg: Any) -> list[RgbdSet]:
        if not self.need_colour:
            self.counters["colour_ignored"] += 1
            return []
        stamp = message_stamp_ns(msg)
        if not self._accept(stamp, "colour"):
            return []
        self._colour.append((stamp, msg))
        if self._last_colour_ns is not None:
            self._colour_steps.append(stamp - self._last_colour_ns)
        self._last_colour_ns = stamp
        return self._decide()

    @property
    def waiting(self) -> tuple[int, int]:
        """(depth, colour) messages buffered, not yet decided."""
        return len(self._depth), len(self._colour)

    # -- pairing -----------------------------------------------------------------------------
    def _accept(self, stamp: int, stream: str) -> bool:
        """False for a repeated stamp (dropped); a stamp that went back resets both buffers."""
        last = self._last_depth_ns if stream == "depth" else self._last_colour_ns
        if last is None or stamp > last:
            return True
        if stamp == last:
            self.counters[f"duplicate_{stream}"] += 1
            return False
        self.counters["stamp_reset"] += 1
        self.counters["unpaired_depth"] += len(self._depth)
        self.counters["unpaired_colour"] += len(self._colour)
        self._depth.clear()
        self._colour.clear()
        self._last_depth_ns = self._last_colour_ns = None
        self._colour_steps.clear()
        return True

    def _decide(self) -> list[RgbdSet]:
        decided: list[RgbdSet] = []
        while self._depth:
            depth_ns, depth = self._depth[0]
            self._drop_colour_before(depth_ns - self.max_gap_ns)
            verdict = self._verdict(depth_ns)
            if verdict is None:
                break  # a nearer colour image may still come
            self._depth.popleft()
            if verdict < 0:
                self.counters["unpaired_depth"] += 1
                continue
            for _ in range(verdict):  # older than the chosen one: no later depth image is nearer to them
                self._colour.popleft()
                self.counters["unpaired_colour"] += 1
            _, colour = self._colour.popleft()
            decided.append(RgbdSet(depth, colour, self.info))
        if not self._depth and self._last_depth_ns is not None:  # every later depth image is newer still
            self._drop_colour_before(self._last_depth_ns - self.max_gap_ns)
        self._trim(self._depth, "unpaired_depth")
        self._trim(self._colour, "unpaired_colour")
        return self._emit(decided, "paired")

    def _verdict(self, depth_ns: int) -> int | None:
        """Index of the buffered colour image to pair with the depth image at ``depth_ns``, -1 if
        none can ever be near enough, None while a nearer one may still come.

        The next colour image is stamped at least one colour period (the shortest step of the last
        few stamps) after the last one, so a buffered image at least that near is final: the depth
        image is paired without waiting for one more colour image (one frame of latency)."""
        last = self._last_colour_ns
        if last is None:
            return None
        nearest = min(range(len(self._colour)), key=lambda i: abs(self._colour[i][0] - depth_ns), default=-1)
        distance = abs(self._colour[nearest][0] - depth_ns) if nearest >= 0 else None
        if distance is not None and distance > self.max_gap_ns:
            nearest, distance = -1, None
        if last >= depth_ns:  # every later colour image is farther than the buffered ones
            return nearest
        if not self._colour_steps:
            return None
        next_distance = last + min(self._colour_steps) - depth_ns  # the soonest the next one can be
        if distance is not None and next_distance >= distance:
            return nearest
        # No buffered colour is near enough: wait for the next one rather than predict that it cannot
        # be, since stamps jitter (a step shorter than every recent one is common) and a bridge may
        # deliver a frame's depth before its colour. The next colour, or the buffer limit, decides.
        return None

    def _drop_colour_before(self, stamp_ns: int) -> None:
        while self._colour and self._colour[0][0] < stamp_ns:
            self._colour.popleft()
            self.counters["unpaired_colour"] += 1

    def _trim(self, queue: collections.deque[tuple[int, Any]], counter: str) -> None:
        while len(queue) > self.buffer:
            queue.popleft()
            self.counters[counter] += 1

    def _emit(self, sets: list[RgbdSet], counter: str) -> list[RgbdSet]:
        """The sets, once a camera info is known; without one they are counted and dropped."""
        if self.info is None:
            self.counters["waiting_for_info"] += len(sets)
            return []
        self.counters[counter] += len(sets)
        return sets


# -- conversion ------------------------------------------------------------------------------
def colour_rgb(msg: Any, where: str = "colour") -> np.ndarray:
    """(H, W, 3) uint8 RGB of a colour ``Image`` or a ``CompressedImage``."""
    if getattr(msg, "__msgtype__", "") == COMPRESSED_TYPE:
        return compressed_to_rgb(msg, f"{where} (CompressedImage)")
    return colour_to_rgb(msg, where)


def check_mount(height_m: float | None, pitch_rad: float | None, height_flag: str, pitch_flag: str) -> None:
    """``ValueError`` naming the flag when a given mount value is outside what a camera frame may
    carry (docs/PROTOCOL.md, "Limits"); ``None`` (not given) passes. Checked once at start, since
    every frame with such a mount would be refused, one warning at a time."""
    low, high = LIMITS.camera_height_m
    if height_m is not None and not low <= height_m <= high:
        raise ValueError(
            f"{height_flag} {height_m:g}: the optical centre's height above the floor must be within {low:g}-{high:g} m"
        )
    limit = LIMITS.pitch_abs_rad
    if pitch_rad is not None and not abs(pitch_rad) <= limit:
        raise ValueError(
            f"{pitch_flag}: a downward tilt of {pitch_rad:.4g} rad ({math.degrees(pitch_rad):.1f} deg) is outside "
            f"+-{limit:g} rad (+-{math.degrees(limit):.1f} deg; 0 = level, positive = looking down)"
        )


def frame_from_ros(rgbd: RgbdSet, *, robot: str, seq: int, height_m: float, pitch_rad: float, source: str) -> CameraFrame:
    """The ``CameraFrame`` of one paired set: stamp = the depth image's header stamp, camera =
    the camera info's intrinsics with the mount's ``height_m`` (optical centre above the floor, m)
    and ``pitch_rad`` (downward tilt, rad). ``RosMessageError`` names what is wrong: an unsupported
    encoding, a camera info or colour image of another size than the depth image, a camera map out
    of the product's limits, a stamp more than a minute ahead of this clock."""
    depth = depth_to_mm(rgbd.depth, "depth image")
    h, w = depth.shape
    intrinsics = intrinsics_from_camera_info(rgbd.info, "camera_info")
    iw, ih = int(intrinsics["width"]), int(intrinsics["height"])
    if (iw, ih) != (w, h):
        raise RosMessageError(
            f"camera_info is for a {iw}x{ih} image but the depth image is {w}x{h}: "
            "subscribe the camera info of the depth image (e.g. aligned_depth_to_color/camera_info)"
        )
    rgb = None
    if rgbd.colour is not None:
        rgb = colour_rgb(rgbd.colour, "colour image")
        if rgb.shape[:2] != (h, w):
            raise RosMessageError(
                f"colour image is {rgb.shape[1]}x{rgb.shape[0]} but the depth image is {w}x{h}: publish depth "
                "registered (aligned) to the colour camera, e.g. realsense2_camera with align_depth.enable:=true "
                "(topic aligned_depth_to_color/image_raw), or use --no-colour"
            )
    camera = {
        **{k: intrinsics[k] for k in ("fx", "fy", "cx", "cy")},
        "width": w,
        "height": h,
        "height_m": float(height_m),
        "pitch_rad": float(pitch_rad),
    }
    try:
        camera = decode_camera(camera, "camera")
    except MessageError as exc:
        raise RosMessageError(f"{exc} (from camera_info and the mount's height_m / pitch_rad)") from None
    try:  # a stamp far ahead would make the later stages take every following frame as stale
        stamp_ns = as_stamp(message_stamp_ns(rgbd.depth), "depth image header.stamp")
    except MessageError as exc:
        raise RosMessageError(str(exc)) from None
    return CameraFrame(
        robot=robot,
        seq=int(seq),
        stamp_ns=stamp_ns,
        camera=camera,
        depth_mm=depth,
        rgb=rgb,
        source=source,
    )
