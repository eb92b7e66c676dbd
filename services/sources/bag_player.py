"""Camera frames from the RGB-D topics of an MCAP file or rosbag2 directory (no Zenoh here).

``BagSource(path, BagOptions(...))`` opens the file with ``rosbags`` (the messages are decoded with
the type definitions the file carries, so a robot's own builds of ``sensor_msgs`` read too), picks
the depth, colour and camera-info topics, and ``frames()`` yields one ``PlayedFrame`` per depth
image paired with a colour image, in log-time order. Pairing and conversion are those of the ROS 2
camera input (``services/sources/ros_rgbd.py``): nearest colour stamp within ``max_gap_ns``, the
latest camera info latched (the file's first one is latched before playing, so the first frames are
not lost to an info logged a little after them), stamp = the depth image's header stamp. Messages
logged at the same time are pushed camera info first, then colour, then depth, so a depth image
finds the colour image of its own stamp already there whatever order the file holds them in.

Topics, when no option names them: the file's own ``record`` topics when it is a recording made by
``python -m services.sources record`` (``recording.py``; one robot's), else the first of the
RealSense layouts in ``REALSENSE_TOPICS`` whose depth topic it has. An option overrides one topic
and leaves the others at that choice; ``compressed`` plays ``<rgb topic>/compressed``.

A recording made by ``record`` also gives back each frame's ``seq``, ``source``, camera map (mount
height and pitch), ``truth`` and ``odom`` (its ``payload/camera`` topic), so the run is replayed as
it was; other files number their paired frames 0, 1, 2... and take the mount from the options.

Bad input raises ``BagError`` (a ``ValueError``) naming the file and, where it applies, the topic and
what was wrong: no such file, not a bag (corrupt, truncated), a named topic the file does not have
(with the topics and types it has), a topic of another type than the one asked for. A message that
does not decode or convert (an unsupported encoding, a size mismatch) is counted in ``counters`` and
skipped; the first such error is kept in ``first_error``.
"""

from __future__ import annotations

import collections
import logging
import re
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import msgpack
import numpy as np

from common.messages import camera_frame
from common.messages.camera_frame import CameraFrame
from common.messages.codec import MessageError
from common.messages.image import encode_image
from common.ros.images import depth_to_mm
from common.ros.types import RosMessageError
from services.sources.recording import CAMERA_INFO_TYPE, CAMERA_META_ENCODING, COMPRESSED_TYPE, IMAGE_TYPE, RecordTopics
from services.sources.ros_rgbd import DEFAULT_MAX_GAP_NS, RgbdPairer, RgbdSet, frame_from_ros, message_stamp_ns

log = logging.getLogger("growl.bag")

# (colour, depth, camera info): realsense2_camera 4.x (node "camera" in namespace "camera"), then 3.x,
# both with align_depth.enable:=true (the product needs depth registered to the colour camera)
REALSENSE_TOPICS = tuple(
    (f"{ns}/color/image_raw", f"{ns}/aligned_depth_to_color/image_raw", f"{ns}/aligned_depth_to_color/camera_info")
    for ns in ("/camera/camera", "/camera")
)
_RECORDED_DEPTH = re.compile(r"^/growl/([^/]+)/camera/depth/image_raw$")
COLOUR_TYPES = (IMAGE_TYPE, COMPRESSED_TYPE)


class BagError(ValueError):
    """A file that cannot be played as asked; the text names the file (and topic) and what was wrong."""


@dataclass(frozen=True)
class BagOptions:
    """What to play: topic names (None: chosen as the module docstring says) and the mount of the
    camera (None: the recorded one; a file not made by ``record`` needs both, since ROS images carry
    no mounting pose)."""

    rgb_topic: str | None = None
    depth_topic: str | None = None
    info_topic: str | None = None
    compressed: bool = False
    colour: bool = True  # False: depth only, colour topics ignored
    robot: str = "robot"
    height_m: float | None = None
    pitch_rad: float | None = None
    max_gap_ns: int = DEFAULT_MAX_GAP_NS


@dataclass(frozen=True)
class BagTopics:
    """The chosen topics; ``meta``: the ``payload/camera`` topic of a ``record`` file, else None."""

    depth: str
    info: str
    rgb: str | None
    meta: str | None = None


@dataclass(frozen=True)
class PlayedFrame:
    """One frame to publish, and the colour message's JPEG bytes when it was a JPEG
    ``CompressedImage`` (published as they are, without decoding and encoding again)."""

    frame: CameraFrame
    jpeg: bytes | None = None


def list_topics(topics: dict[str, str]) -> str:
    """``topic (type), ...`` of a file, sorted, for error messages."""
    return ", ".join(f"{name} ({typename})" for name, typename in sorted(topics.items())) or "none"


def choose_topics(topics: dict[str, str], options: BagOptions, where: str) -> BagTopics:
    """The topics to play from ``topics`` (name -> type), checked to exist with the right types."""
    recorded = sorted({m.group(1) for m in map(_RECORDED_DEPTH.match, topics) if m})
    if options.depth_topic is None:
        if len(recorded) > 1:
            robots = ", ".join(recorded)
            raise BagError(f"{where} records robots {robots}: choose one with --depth-topic; its topics: {list_topics(topics)}")
        robot = recorded[0] if recorded else None
    else:
        named = _RECORDED_DEPTH.match(options.depth_topic)
        # another depth topic named in a recording of one robot: the other topics stay the recording's
        robot = named.group(1) if named else (recorded[0] if len(recorded) == 1 else None)
    defaults: tuple[str | None, str, str]
    meta = None
    if robot is not None:  # a recording made by ``record``
        own = RecordTopics(robot)
        defaults = (own.colour if own.colour in topics else None, own.depth, own.depth_info)
        meta = own.payload("camera") if own.payload("camera") in topics else None
    else:
        defaults = next((t for t in REALSENSE_TOPICS if t[1] in topics), REALSENSE_TOPICS[0])
    rgb = options.rgb_topic if options.rgb_topic is not None else defaults[0]
    if rgb is not None and options.compressed and not rgb.endswith("/compressed"):
        rgb = f"{rgb}/compressed"
    chosen = BagTopics(
        depth=options.depth_topic or defaults[1],
        info=options.info_topic or defaults[2],
        rgb=rgb if options.colour else None,
        meta=meta,
    )
    if options.colour and chosen.rgb is None:
        raise BagError(f"{where}: no colour topic (give --rgb-topic, or --no-colour); its topics: {list_topics(topics)}")
    wanted: list[tuple[str, str, tuple[str, ...]]] = [
        (chosen.depth, "--depth-topic", (IMAGE_TYPE,)),
        (chosen.info, "--info-topic", (CAMERA_INFO_TYPE,)),
    ]
    if chosen.rgb is not None:
        wanted.append((chosen.rgb, "--rgb-topic", COLOUR_TYPES))
    missing = [f"{topic} ({flag})" for topic, flag, _ in wanted if topic not in topics]
    if missing:
        raise BagError(f"{where} has no topic {', '.join(missing)}; its topics: {list_topics(topics)}")
    for topic, flag, types in wanted:
        if topics[topic] not in types:
            raise BagError(f"{where}: topic {topic} ({flag}) holds {topics[topic]}, expected {' or '.join(types)}")
    return chosen


def jpeg_bytes(colour: Any) -> bytes | None:
    """The file bytes of a JPEG ``CompressedImage`` (by its SOI marker, whatever ``format`` says)."""
    if colour is None or getattr(colour, "__msgtype__", "") != COMPRESSED_TYPE:
        return None
    data = np.asarray(colour.data, dtype=np.uint8).tobytes()
    return data if data[:2] == b"\xff\xd8" else None


def frame_payload(played: PlayedFrame, depth_format: str = "raw") -> bytes:
    """The ``growl.camera_frame`` bytes of a played frame: colour JPEG bytes passed through when
    there are some, else JPEG-encoded."""
    frame = played.frame
    if played.jpeg is None or frame.rgb is None:
        return camera_frame.encode(frame, rgb_format="jpeg", depth_format=depth_format)
    obj = msgpack.unpackb(camera_frame.encode(replace(frame, rgb=None), depth_format=depth_format), raw=False)
    obj["rgb"] = {"format": "jpeg", "dtype": "|u1", "shape": list(frame.rgb.shape), "data": played.jpeg}
    return msgpack.packb(obj, use_bin_type=True)


def recorded_frame(meta: bytes, depth_mm: np.ndarray, where: str) -> CameraFrame:
    """The recorded camera frame (seq, source, camera, truth, odom, stamp) of a ``payload/camera``
    map, decoded and checked by the camera frame's own decoder with the depth image put back."""
    try:
        obj = msgpack.unpackb(meta, raw=False)
        if not isinstance(obj, dict):
            raise MessageError(f"a camera payload map, got {type(obj).__name__}")
        obj = {**obj, "depth": encode_image(depth_mm, "raw"), "rgb": None}
        return camera_frame.decode(msgpack.packb(obj, use_bin_type=True))
    except (MessageError, ValueError) as exc:
        raise RosMessageError(f"{where}: recorded camera payload: {exc}") from None


class BagSource:
    """One file's camera frames (module docstring). Use as a context manager."""

    def __init__(self, path: Path, options: BagOptions) -> None:
        from rosbags.highlevel import AnyReader

        self.path = Path(path)
        self.options = options
        if not self.path.exists():
            raise BagError(f"{self.path}: no such file or directory")
        if self.path.is_dir() and not (self.path / "metadata.yaml").is_file():
            # a bag whose metadata.yaml is lost: its storage files still play one by one
            inside = sorted(p.name for p in self.path.iterdir() if p.suffix in (".mcap", ".db3"))[:3]
            hint = f"; it holds {', '.join(inside)}: give one of those files" if inside else ""
            raise BagError(
                f"{self.path}: a directory without metadata.yaml, so not a rosbag2 directory (give an MCAP file or a bag){hint}"
            )
        try:
            self.reader = AnyReader([self.path])
            self.reader.open()
        except Exception as exc:  # rosbags raises its own, struct, index and unicode errors on a bad file
            raise BagError(f"{self.path}: not a readable MCAP file or rosbag2 directory ({type(exc).__name__}: {exc})") from None
        try:
            self.topic_types = {name: info.msgtype or "?" for name, info in self.reader.topics.items()}
            self.topics = choose_topics(self.topic_types, options, str(self.path))
            if self.topics.meta is None and (options.height_m is None or options.pitch_rad is None):
                raise BagError(
                    f"{self.path} is not a recording made by `record`, so it does not say how the camera is mounted: "
                    "give its height above the floor and its downward tilt (--height-m M --pitch-deg DEG)"
                )
        except BaseException:
            self.reader.close()
            raise
        self.counters: collections.Counter[str] = collections.Counter()
        self.first_error: str | None = None
        self.pairer = RgbdPairer(max_gap_ns=options.max_gap_ns, need_colour=options.colour)
        self._meta: dict[int, bytes] = {}  # stamp_ns -> a recorded camera payload without its images
        self._next_seq = 0

    def __enter__(self) -> BagSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.reader.close()

    def _connections(self, *topics: str | None) -> list[Any]:
        return [c for c in self.reader.connections if c.topic in topics]

    def _messages(self, connections: list[Any]) -> Iterator[tuple[str, int, Any]]:
        """``(topic, log time, decoded message)`` in log-time order; an undecodable message is counted
        and skipped; a file that breaks off raises ``BagError``."""
        try:
            for connection, log_time, raw in self.reader.messages(connections=connections):
                try:
                    message = self.reader.deserialize(raw, connection.msgtype)
                except Exception as exc:  # a message that is not what its connection says
                    self._skip("undecodable", f"{connection.topic}: not a valid {connection.msgtype} ({exc})")
                    continue
                yield connection.topic, log_time, message
        except BagError:
            raise
        except Exception as exc:
            after = self.counters["frames"]
            raise BagError(f"{self.path}: cannot read on after {after} frames ({type(exc).__name__}: {exc})") from None

    def _skip(self, counter: str, why: str) -> None:
        self.counters[counter] += 1
        if self.first_error is None:
            self.first_error = why
        if self.counters[counter] <= 3:
            log.warning("%s: skipped: %s", self.path, why)

    def _load_recorded(self) -> None:
        """Latch the first camera info; index a ``record`` file's camera payloads by stamp."""
        for _, _, info in self._messages(self._connections(self.topics.info)):
            self.pairer.push_info(info)
            break
        if self.topics.meta is None:
            return
        for _, _, payload in self._messages(self._connections(self.topics.meta)):
            if str(payload.encoding) == CAMERA_META_ENCODING:
                self._meta[message_stamp_ns(payload)] = np.asarray(payload.data, dtype=np.uint8).tobytes()

    def frames(self) -> Iterator[PlayedFrame]:
        """Every paired frame of the file, once, in order."""
        self._load_recorded()
        t = self.topics
        push: dict[str | None, Any] = {t.depth: self.pairer.push_depth, t.info: self.pairer.push_info}
        if t.rgb is not None:
            push[t.rgb] = self.pairer.push_colour
        rank = {t.info: 0, t.rgb: 1, t.depth: 2}
        batch: list[tuple[str, Any]] = []  # messages logged at one time, pushed info, colour, depth
        batch_time = None
        for topic, log_time, message in self._messages(self._connections(t.depth, t.info, t.rgb)):
            if log_time != batch_time and batch:
                yield from self._push(sorted(batch, key=lambda m: rank[m[0]]), push)
                batch = []
            batch_time = log_time
            batch.append((topic, message))
        yield from self._push(sorted(batch, key=lambda m: rank[m[0]]), push)

    def _push(self, messages: list[tuple[str, Any]], push: dict[str | None, Any]) -> Iterator[PlayedFrame]:
        for topic, message in messages:
            try:
                sets = push[topic](message)
            except Exception as exc:  # a header without a stamp, say
                self._skip("unusable", f"{topic}: {type(exc).__name__}: {exc}")
                continue
            for rgbd in sets:
                played = self._convert(rgbd)
                if played is not None:
                    self.counters["frames"] += 1
                    yield played

    def why_no_frame(self) -> str:
        """After ``frames()`` gave none: what the file lacked, in the words of the options that
        change it (the first message that did not decode or convert, else the pairing's counts)."""
        if self.first_error is not None:
            return self.first_error
        t, c = self.topics, self.pairer.counters
        gap_ms = self.options.max_gap_ns / 1e6
        if c["waiting_for_info"]:
            return f"{t.info} (--info-topic) holds no camera info message, so no frame has intrinsics"
        if c["unpaired_depth"] or c["unpaired_colour"]:
            return (
                f"no depth image on {t.depth} had a colour image on {t.rgb} within --max-gap-ms {gap_ms:g} "
                f"({c['unpaired_depth']} depth and {c['unpaired_colour']} colour images unpaired): compare their "
                "header stamps, raise --max-gap-ms, or play depth alone with --no-colour"
            )
        return f"{t.depth} (--depth-topic) holds no depth image that could be paired"

    def _convert(self, rgbd: RgbdSet) -> PlayedFrame | None:
        o = self.options
        stamp = message_stamp_ns(rgbd.depth)
        meta = self._meta.get(stamp)
        try:
            if meta is not None:
                where = f"{self.path}: {self.topics.meta} at stamp {stamp}"
                recorded = recorded_frame(meta, depth_to_mm(rgbd.depth, "depth image"), where)
                height = recorded.camera["height_m"] if o.height_m is None else o.height_m
                pitch = recorded.camera["pitch_rad"] if o.pitch_rad is None else o.pitch_rad
                frame = frame_from_ros(rgbd, robot=o.robot, seq=recorded.seq, height_m=height, pitch_rad=pitch, source="")
                camera = {**recorded.camera, "height_m": height, "pitch_rad": pitch}
                frame = replace(recorded, robot=o.robot, rgb=frame.rgb, depth_mm=frame.depth_mm, camera=camera)
            elif o.height_m is None or o.pitch_rad is None:  # a record file missing this frame's payload
                self._skip("unrecorded", f"{self.topics.depth} at stamp {stamp}: no recorded camera payload, and no mount given")
                return None
            else:
                seq, source = self._next_seq, f"bag:{self.path.name}"
                frame = frame_from_ros(rgbd, robot=o.robot, seq=seq, height_m=o.height_m, pitch_rad=o.pitch_rad, source=source)
                self._next_seq += 1
        except (RosMessageError, MessageError) as exc:
            self._skip("unconvertible", str(exc))
            return None
        return PlayedFrame(frame, jpeg_bytes(rgbd.colour) if frame.rgb is not None else None)
