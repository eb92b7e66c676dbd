"""ROS 2 message types and CDR (de)serialisation, without ROS installed (``rosbags``).

One type store for the whole product: the standard ROS 2 Humble messages (``sensor_msgs``,
``geometry_msgs``, ``visualization_msgs``, ...) plus the product's own ``.msg`` files in
``common/ros/msg/<package>/msg/<Type>.msg`` (``growl_msgs`` and the ROS4HRI-layout ``hri_msgs/Group``).
A ROS 2 system exchanges these as raw CDR through zenoh-bridge-ros2dds; every CDR sample the product
puts on Zenoh carries the encoding ``application/cdr;<type name>`` (:func:`cdr_encoding`), so any
client can tell what it holds without knowing the key.

Type names are the ROS 2 interface names, ``<package>/msg/<Type>`` (e.g. ``sensor_msgs/msg/Image``).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MSG_DIR = Path(__file__).resolve().parent / "msg"
CDR_ENCODING = "application/cdr"
NS_PER_S = 1_000_000_000


class RosMessageError(ValueError):
    """A CDR payload that does not decode as the type it should be, or a ROS message whose content
    the product cannot use (an unknown image encoding, a camera info without focal lengths...).
    The text names the type or key and what was wrong."""


def custom_msg_files() -> dict[str, Path]:
    """``{type name: path}`` of the product's own ``.msg`` files."""
    return {f"{p.parent.parent.name}/msg/{p.stem}": p for p in sorted(MSG_DIR.glob("*/msg/*.msg"))}


@functools.cache
def typestore() -> Typestore:
    """The standard Humble types plus the product's own (built once per process)."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, path in custom_msg_files().items():
        types.update(get_types_from_msg(path.read_text(encoding="utf-8"), name))
    store.register(types)
    return store


def message_class(typename: str) -> Any:
    """The Python class of a ROS type, e.g. ``message_class("std_msgs/msg/Header")``."""
    try:
        return typestore().types[typename]
    except KeyError:
        raise RosMessageError(f"unknown ROS message type {typename!r}") from None


def serialize(message: Any, typename: str | None = None) -> bytes:
    """CDR bytes of ``message`` (little-endian, with the 4-byte encapsulation header ROS 2 uses)."""
    name = typename or message.__msgtype__
    return bytes(typestore().serialize_cdr(message, name))


def deserialize(data: bytes | bytearray | memoryview, typename: str, where: str = "") -> Any:
    """The message of ``typename`` in ``data``; ``RosMessageError`` naming ``where`` (a key or a file)
    and the type when the bytes are not a valid CDR sample of it (wrong type, truncated, garbage)."""
    raw = bytes(data)
    at = f"{where}: " if where else ""
    if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1):
        raise RosMessageError(f"{at}not a CDR sample of {typename} (bad encapsulation header {raw[:4].hex() or 'empty'})")
    try:
        message = typestore().deserialize_cdr(raw, typename)
    except Exception as exc:  # rosbags raises struct, index, unicode and value errors on bad bytes
        raise RosMessageError(f"{at}not a valid CDR sample of {typename}: {type(exc).__name__}: {exc}") from None
    return message


def cdr_encoding(typename: str) -> str:
    """The Zenoh encoding of a CDR sample of ``typename``: ``application/cdr;<typename>``."""
    return f"{CDR_ENCODING};{typename}"


def typename_of_encoding(encoding: str) -> str | None:
    """The ROS type named by an ``application/cdr;<type>`` encoding, else None."""
    prefix = f"{CDR_ENCODING};"
    text = str(encoding)
    return text[len(prefix) :] if text.startswith(prefix) and len(text) > len(prefix) else None


def ros_time(stamp_ns: int) -> Any:
    """``builtin_interfaces/msg/Time`` of a stamp in ns since the epoch."""
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return message_class("builtin_interfaces/msg/Time")(sec=sec, nanosec=nanosec)


def ros_duration(duration_ns: int) -> Any:
    """``builtin_interfaces/msg/Duration`` of a non-negative duration in ns."""
    sec, nanosec = divmod(max(0, int(duration_ns)), NS_PER_S)
    return message_class("builtin_interfaces/msg/Duration")(sec=sec, nanosec=nanosec)


def stamp_ns_of(time_msg: Any) -> int:
    """ns since the epoch of a ``builtin_interfaces/msg/Time`` (or Duration)."""
    return int(time_msg.sec) * NS_PER_S + int(time_msg.nanosec)


def header(stamp_ns: int, frame_id: str) -> Any:
    """``std_msgs/msg/Header`` with the capture stamp and the coordinates' frame."""
    return message_class("std_msgs/msg/Header")(stamp=ros_time(stamp_ns), frame_id=str(frame_id))


def message_definition(typename: str) -> str:
    """The ``ros2msg`` text of a type with its dependencies (what rosbag2 and MCAP store as schema)."""
    return str(typestore().generate_msgdef(typename)[0])
