"""The ROS 2 camera input's step: CDR samples by key in, ``growl.camera_frame`` payloads out (no Zenoh).

zenoh-bridge-ros2dds forwards each ROS 2 topic ``/a/b`` as raw CDR on the Zenoh key ``a/b``. This
step takes one sample at a time (its key, its bytes and its Zenoh encoding), decodes it as the type
its key carries, pairs depth and colour by stamp (``ros_rgbd.RgbdPairer``), converts each pair
(``ros_rgbd.frame_from_ros``) and encodes it as the product's camera frame, with seq numbers that
increase by one per published frame.

A bad sample never stops the stream and never costs the valid samples around it: it is refused on
its own, counted by why, and its error names the key and what was wrong (``Fed.errors``):

==============  =====================================================================================
wrong_type      the sample's encoding says ``application/cdr;<type>`` of another type than the key's
bad_sample      the bytes are not a CDR sample of the key's type (garbage, truncated, another type)
bad_encoding    an image encoding the product cannot read (e.g. depth ``8UC1``, colour ``yuv422``)
bad_info        a camera info without usable intrinsics (the previous one stays latched)
bad_frame       a pair that does not convert: sizes differ, camera info of another image, limits
==============  =====================================================================================

plus the pairer's counters (``paired``, ``unpaired_depth``, ``unpaired_colour``, ``waiting_for_info``...).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from common.messages import camera_frame
from common.messages.codec import MessageError
from common.ros.images import COLOUR_ENCODINGS, DEPTH_ENCODINGS, intrinsics_from_camera_info
from common.ros.types import RosMessageError, deserialize, typename_of_encoding
from services.sources.ros_rgbd import COMPRESSED_TYPE, DEFAULT_MAX_GAP_NS, RgbdPairer, RgbdSet, frame_from_ros, message_stamp_ns

IMAGE_TYPE = "sensor_msgs/msg/Image"
INFO_TYPE = "sensor_msgs/msg/CameraInfo"
ERROR_COUNTERS = ("wrong_type", "bad_sample", "bad_encoding", "bad_info", "bad_frame")


@dataclass(frozen=True)
class RosCameraTopics:
    """The Zenoh keys of the three bridged topics and the colour topic's type (``sensor_msgs/msg/Image``
    or ``sensor_msgs/msg/CompressedImage``); ``colour`` None: depth only."""

    depth: str
    info: str
    colour: str | None = None
    colour_type: str = IMAGE_TYPE

    def __post_init__(self) -> None:
        if self.colour_type not in (IMAGE_TYPE, COMPRESSED_TYPE):
            raise ValueError(f"colour_type must be {IMAGE_TYPE} or {COMPRESSED_TYPE}, got {self.colour_type!r}")
        keys = [k for k in (self.depth, self.info, self.colour) if k is not None]
        if len(set(keys)) != len(keys):
            raise ValueError(f"the depth, colour and camera info keys must differ, got {keys}")

    def typename(self, key: str) -> str:
        """The ROS type carried on ``key``; ``ValueError`` for a key that is none of the three."""
        if key == self.depth:
            return IMAGE_TYPE
        if key == self.info:
            return INFO_TYPE
        if key == self.colour:
            return self.colour_type
        raise ValueError(f"{key!r} is not one of the camera topics ({self.depth}, {self.colour}, {self.info})")


@dataclass
class Fed:
    """What one sample produced: ``(seq, payload)`` of each camera frame to publish, oldest first, and
    the errors of what was refused (each names the key or the frame)."""

    payloads: list[tuple[int, bytes]] = field(default_factory=list)
    errors: list[RosMessageError] = field(default_factory=list)


class RosCameraStep:
    """Feed it every sample of the three topics with ``feed(key, data, encoding)``.

    Args:
        topics: the keys and the colour type.
        robot: the robot id of the camera frames.
        height_m: optical centre height above the floor, metres.
        pitch_rad: downward tilt of the optical axis, radians (positive = looking down).
        source: the camera frames' ``source`` field.
        max_gap_ns: the largest depth-colour stamp difference that still pairs.
        buffer: messages each topic keeps while waiting for a partner.
        jpeg_quality, depth_format: how the camera frame carries the images (colour as JPEG).
    """

    def __init__(
        self,
        topics: RosCameraTopics,
        *,
        robot: str,
        height_m: float,
        pitch_rad: float,
        source: str = "ros",
        max_gap_ns: int = DEFAULT_MAX_GAP_NS,
        buffer: int = 8,
        jpeg_quality: int = 85,
        depth_format: str = "raw",
    ) -> None:
        self.topics = topics
        self.robot = robot
        self.height_m = float(height_m)
        self.pitch_rad = float(pitch_rad)
        self.source = source
        self.jpeg_quality = int(jpeg_quality)
        self.depth_format = depth_format
        self.pairer = RgbdPairer(max_gap_ns, need_colour=topics.colour is not None, buffer=buffer)
        self.errors: dict[str, int] = dict.fromkeys(ERROR_COUNTERS, 0)
        self.next_seq = 0

    @property
    def counters(self) -> dict[str, int]:
        """The pairer's counters and the refusals by kind (a new dict)."""
        return {**self.pairer.counters, **self.errors}

    def feed(self, key: str, data: bytes, encoding: str = "") -> Fed:
        """Decode one sample of ``key`` and return what it completed."""
        fed = Fed()
        try:
            msg = self.decode(key, data, encoding)
        except RosMessageError as exc:
            fed.errors.append(exc)
            return fed
        for rgbd in self.push(key, msg):
            try:
                payload = self.encode(rgbd, self.next_seq)
            except (RosMessageError, MessageError) as exc:
                self.errors["bad_frame"] += 1
                fed.errors.append(RosMessageError(f"{self._frame_name(rgbd)}: {exc}"))
                continue
            fed.payloads.append((self.next_seq, payload))
            self.next_seq += 1
        return fed

    # -- the three stages (the benchmark times them one by one) --------------------------------
    def decode(self, key: str, data: bytes, encoding: str = "") -> Any:
        """The message of ``key``'s type in ``data``; ``RosMessageError`` (counted) naming the key."""
        typename = self.topics.typename(key)
        said = typename_of_encoding(encoding)
        if said is not None and said != typename:
            self.errors["wrong_type"] += 1
            raise RosMessageError(f"{key}: the sample is {said} (encoding {encoding}), this key carries {typename}")
        try:
            msg = deserialize(data, typename, where=key)
        except RosMessageError as exc:
            self.errors["bad_sample"] += 1
            hint = ""
            if key == self.topics.colour:
                other = "--compressed-topic" if typename == IMAGE_TYPE else "--colour-topic"
                hint = f" (if the topic is of the other colour type, give it with {other})"
            raise RosMessageError(f"{exc}{hint}") from None
        self._check(key, msg)
        return msg

    def push(self, key: str, msg: Any) -> list[RgbdSet]:
        """Hand a decoded message to the pairer; the sets it completed."""
        if key == self.topics.info:
            return self.pairer.push_info(msg)
        if key == self.topics.depth:
            return self.pairer.push_depth(msg)
        return self.pairer.push_colour(msg)

    def encode(self, rgbd: RgbdSet, seq: int) -> bytes:
        """The ``growl.camera_frame`` payload of one set (colour as JPEG)."""
        frame = frame_from_ros(
            rgbd, robot=self.robot, seq=seq, height_m=self.height_m, pitch_rad=self.pitch_rad, source=self.source
        )
        return camera_frame.encode(frame, rgb_format="jpeg", depth_format=self.depth_format, jpeg_quality=self.jpeg_quality)

    # -- checks made on arrival, so one bad message is refused alone ------------------------------
    def _check(self, key: str, msg: Any) -> None:
        if key == self.topics.info:
            try:
                intrinsics_from_camera_info(msg, key)
            except RosMessageError:
                self.errors["bad_info"] += 1
                raise
            return
        if key == self.topics.colour and self.topics.colour_type == COMPRESSED_TYPE:
            return  # the file's own header is checked when it is decoded
        allowed = DEPTH_ENCODINGS if key == self.topics.depth else COLOUR_ENCODINGS
        if str(msg.encoding) not in allowed:
            self.errors["bad_encoding"] += 1
            what = "depth" if key == self.topics.depth else "colour"
            raise RosMessageError(
                f"{key}: {what} image encoding {str(msg.encoding)!r} is not supported (use one of {', '.join(allowed)})"
            )

    def _frame_name(self, rgbd: RgbdSet) -> str:
        colour = f", colour {self.topics.colour}" if rgbd.colour is not None else ""
        return f"frame of {message_stamp_ns(rgbd.depth)} ns (depth {self.topics.depth}{colour}, info {self.topics.info})"
