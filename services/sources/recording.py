"""A run's payloads as ROS 2 messages in one MCAP file (``python -m services.sources record``).

Topics (``<robot>`` = the recorded robot id), one message each per payload received:

* ``/growl/<robot>/camera/depth/image_raw``: ``sensor_msgs/msg/Image`` 16UC1 (mm), the frame's depth;
* ``/growl/<robot>/camera/depth/camera_info``: ``sensor_msgs/msg/CameraInfo``, its intrinsics (no
  distortion), and the same on ``/growl/<robot>/camera/color/camera_info`` (depth is registered);
* ``/growl/<robot>/camera/color/image_raw/compressed``: ``sensor_msgs/msg/CompressedImage``, the
  payload's JPEG bytes as they are (PNG too; a raw colour image is JPEG-encoded);
* ``/ros/<robot>/people/poses``, ``people/tracked``, ``groups/tracked``, ``humans/groups``, ``markers``:
  the ROS messages of each groups payload as the ROS 2 adapter makes them
  (``common/ros/group_messages.py``: PoseArray, TrackedPersonArray, TrackedGroupArray,
  hri_msgs/Group, MarkerArray), on the topics the adapter's default prefix gives them live;
* ``/growl/<robot>/payload/<kind>``: ``growl_msgs/msg/Payload``, every payload as it was (key,
  encoding, msgpack bytes) for ``detections``, ``people``, ``groups``, and ``camera`` without its images.

Every header is stamped with the capture stamp (the payload's ``stamp_ns``); the images' and camera
infos' ``frame_id`` is ``camera_optical_frame``. A message's log time is when the recorder received
its payload (what ``ros2 bag record`` does), so players pace by arrival.

The camera payload is recorded without its ``depth`` and ``rgb`` fields (encoding
``application/msgpack;growl.camera_frame.v1;without-images``): they are the image topics' pixels
(depth lossless, colour the very JPEG bytes), so storing them twice would double the file. With the
image topics it gives back the whole frame: ``seq``, ``source``, the camera map (mount height and
pitch included), ``truth`` and ``odom``, which ``bag`` uses to replay the run exactly
(``services/sources/bag_player.py``).

``McapRecording`` writes through ``rosbags`` under a hidden temporary name next to the output and
renames it at the end, so a half-written file never has the final name.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgpack
import numpy as np

from common.messages import ENCODINGS, camera_frame, detections, groups, people
from common.messages.codec import MessageError, unpack
from common.ros.group_messages import ros_samples
from common.ros.images import array_to_image, camera_info, jpeg_to_compressed, rgb_to_compressed
from common.ros.types import header, message_class, serialize, typestore

PAYLOAD_TYPE = "growl_msgs/msg/Payload"
IMAGE_TYPE = "sensor_msgs/msg/Image"
COMPRESSED_TYPE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
CAMERA_OPTICAL_FRAME = "camera_optical_frame"
CAMERA_META_ENCODING = f"{ENCODINGS[camera_frame.SCHEMA]};without-images"
KINDS = ("camera", "detections", "people", "groups")  # the recorded keys, by what they carry
_DECODERS: dict[str, Callable[[bytes], Any]] = {"detections": detections.decode, "people": people.decode, "groups": groups.decode}
_SCHEMAS = {"camera": camera_frame.SCHEMA, "detections": detections.SCHEMA, "people": people.SCHEMA, "groups": groups.SCHEMA}


@dataclass(frozen=True)
class RecordTopics:
    """The topic names of one robot's recording (module docstring)."""

    robot: str

    @property
    def base(self) -> str:
        return f"/growl/{self.robot}"

    @property
    def depth(self) -> str:
        return f"{self.base}/camera/depth/image_raw"

    @property
    def depth_info(self) -> str:
        return f"{self.base}/camera/depth/camera_info"

    @property
    def colour(self) -> str:
        return f"{self.base}/camera/color/image_raw/compressed"

    @property
    def colour_info(self) -> str:
        return f"{self.base}/camera/color/camera_info"

    def payload(self, kind: str) -> str:
        return f"{self.base}/payload/{kind}"

    def ros(self, topic: str) -> str:
        """A ROS adapter topic (``people/poses``...) where the adapter's default prefix puts it."""
        return f"/ros/{self.robot}/{topic}"


@dataclass(frozen=True)
class RosRecord:
    """One message to write: ``topic``, ROS ``typename`` and the rosbags ``message``."""

    topic: str
    typename: str
    message: Any


def payload_message(stamp_ns: int, frame_id: str, key: str, encoding: str, data: bytes) -> Any:
    """``growl_msgs/msg/Payload`` holding ``data`` as it was published on ``key``."""
    return message_class(PAYLOAD_TYPE)(
        header=header(stamp_ns, frame_id), key=key, encoding=encoding, data=np.frombuffer(data, dtype=np.uint8)
    )


def camera_meta(obj: dict[str, Any]) -> bytes:
    """The msgpack bytes of a camera payload map without its ``depth`` and ``rgb`` fields."""
    return msgpack.packb({k: v for k, v in obj.items() if k not in ("depth", "rgb")}, use_bin_type=True)


def colour_message(rgb_field: dict[str, Any] | None, rgb: np.ndarray | None, stamp_ns: int) -> Any | None:
    """The ``CompressedImage`` of a camera payload's colour: its JPEG (or PNG) file bytes unchanged,
    a raw image JPEG-encoded; None without colour."""
    if rgb_field is None or rgb is None:
        return None
    fmt = rgb_field.get("format")
    if fmt == "jpeg":
        return jpeg_to_compressed(bytes(rgb_field["data"]), stamp_ns, CAMERA_OPTICAL_FRAME)
    if fmt == "png":
        return message_class(COMPRESSED_TYPE)(
            header=header(stamp_ns, CAMERA_OPTICAL_FRAME), format="png", data=np.frombuffer(bytes(rgb_field["data"]), np.uint8)
        )
    return rgb_to_compressed(rgb, stamp_ns, CAMERA_OPTICAL_FRAME, jpeg_quality=90)


def camera_records(data: bytes, key: str, topics: RecordTopics) -> list[RosRecord]:
    """The image, camera-info and payload messages of one ``growl.camera_frame`` payload;
    ``MessageError`` when it does not decode."""
    frame = camera_frame.decode(data)  # validates everything (images, camera map, truth) before any of it is kept
    obj = unpack(data, camera_frame.SCHEMA, camera_frame.VERSION)
    stamp = frame.stamp_ns
    # colour before depth: a player pairing by stamp then finds the colour of a depth image already there
    records = []
    colour = colour_message(obj.get("rgb"), frame.rgb, stamp)
    if colour is not None:
        records.append(RosRecord(topics.colour_info, CAMERA_INFO_TYPE, camera_info(frame.camera, stamp, CAMERA_OPTICAL_FRAME)))
        records.append(RosRecord(topics.colour, COMPRESSED_TYPE, colour))
    records.append(RosRecord(topics.depth_info, CAMERA_INFO_TYPE, camera_info(frame.camera, stamp, CAMERA_OPTICAL_FRAME)))
    records.append(RosRecord(topics.depth, IMAGE_TYPE, array_to_image(frame.depth_mm, "16UC1", stamp, CAMERA_OPTICAL_FRAME)))
    meta = payload_message(stamp, "", key, CAMERA_META_ENCODING, camera_meta(obj))
    records.append(RosRecord(topics.payload("camera"), PAYLOAD_TYPE, meta))
    return records


def product_records(kind: str, data: bytes, key: str, topics: RecordTopics) -> list[RosRecord]:
    """The messages of one payload of ``kind`` (``KINDS``) received on ``key``: a camera frame's
    images (``camera_records``); the payload itself as ``growl_msgs/msg/Payload``; for groups also
    the ROS adapter's messages. ``MessageError`` names the key when the payload does not decode."""
    try:
        if kind == "camera":
            return camera_records(data, key, topics)
        decoded = _DECODERS[kind](data)
    except MessageError as exc:
        raise MessageError(f"{key}: {exc}") from None
    frame_id = str(getattr(decoded, "frame_id", ""))
    record = RosRecord(
        topics.payload(kind), PAYLOAD_TYPE, payload_message(decoded.stamp_ns, frame_id, key, ENCODINGS[_SCHEMAS[kind]], data)
    )
    if kind != "groups":
        return [record]
    return [record, *(RosRecord(topics.ros(s.topic), s.typename, s.message) for s in ros_samples(decoded))]


class McapRecording:
    """Writes ``RosRecord``s to ``out``: one MCAP file when its name ends in ``.mcap``, else a rosbag2
    directory (metadata.yaml + one MCAP file). Connections are added as topics first appear.
    ``compress``: zstd-compressed MCAP chunks (standard MCAP, read by ``ros2 bag``'s MCAP storage,
    Foxglove and rosbags; the demo's raw depth shrinks about 2.5 times for ~5 ms of CPU per frame)."""

    def __init__(self, out: Path, compress: bool = True) -> None:
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        self.out = Path(out)
        if self.out.exists():
            raise FileExistsError(f"{self.out} exists already: recordings are never overwritten")
        if not self.out.parent.is_dir():
            raise FileNotFoundError(f"{self.out.parent} is not a directory (recording to {self.out})")
        self.single_file = self.out.suffix == ".mcap"
        self.staging = self.out.parent / f".{self.out.name}.partial-{os.getpid()}"
        self.bag_dir = self.staging / (self.out.stem if self.single_file else self.out.name)
        try:
            self.staging.mkdir()
        except OSError as exc:  # say so about the folder asked for, not about the hidden staging name
            raise OSError(f"cannot write in {self.out.parent} ({exc.strerror or exc}), recording to {self.out}") from None
        self.writer = Writer(self.bag_dir, version=9, storage_plugin=StoragePlugin.MCAP)
        if compress:
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        self.connections: dict[tuple[str, str], Any] = {}
        self.messages = 0

    def write(self, record: RosRecord, log_time_ns: int) -> None:
        connection = self.connections.get((record.topic, record.typename))
        if connection is None:
            connection = self.writer.add_connection(record.topic, record.typename, typestore=typestore())
            self.connections[(record.topic, record.typename)] = connection
        self.writer.write(connection, int(log_time_ns), serialize(record.message, record.typename))
        self.messages += 1

    def close(self) -> Path:
        """Finish the file (index and summary) and give it its final name; returns it."""
        self.writer.close()
        if self.single_file:
            (self.bag_dir / f"{self.bag_dir.name}.mcap").rename(self.out)
        else:
            self.bag_dir.rename(self.out)
        shutil.rmtree(self.staging)
        return self.out

    def abort(self) -> None:
        """Drop what was written (nothing gets the final name)."""
        self.writer.abort()
        shutil.rmtree(self.staging, ignore_errors=True)
