"""The adapter's pure step: one ``growl.groups`` payload in, its ROS 2 messages out as CDR samples.

``RosBridgeStep(prefix, frame_names)(data, key)`` decodes the payload that arrived on ``key``
(``groups/<robot>``), converts it (common/ros/group_messages.py) and serialises every message, returning
``RosOutput(key, encoding, data)`` items: ``key`` = ``<prefix>/<topic>`` with the prefix's
``{robot}`` replaced by the payload's robot (default prefix ``ros/{robot}``), ``encoding`` =
``application/cdr;<ROS type>``, ``data`` = CDR bytes as ROS 2 sends them (encapsulation header
included). A payload that does not decode, or whose ``robot`` is not its key's, raises
``MessageError`` naming the key; the runner counts it and carries on.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from common.keys import check_chunk, robot_of_key
from common.messages import MessageError, groups
from common.messages.groups import Groups
from common.ros.group_messages import ros_samples
from common.ros.types import cdr_encoding, serialize

ROBOT_FIELD = "{robot}"
DEFAULT_PREFIX = f"ros/{ROBOT_FIELD}"


@dataclass(frozen=True)
class RosOutput:
    """One CDR sample to put: Zenoh ``key``, Zenoh ``encoding`` (``application/cdr;<type>``), ``data``."""

    key: str
    encoding: str
    data: bytes


def check_prefix(template: str) -> str:
    """``template`` if every chunk is a key chunk or ``{robot}`` (empty: keys at the top level),
    else ``ValueError`` naming the chunk."""
    for chunk in template.split("/") if template else ():
        if chunk != ROBOT_FIELD:
            check_chunk(chunk.replace(ROBOT_FIELD, "robot"), f"--ros-prefix chunk {chunk!r} of {template!r}:")
    return template


def resolve_prefix(template: str, robot: str) -> str:
    """The prefix of ``robot``'s keys: ``{robot}`` replaced (``ros/{robot}`` -> ``ros/r1``)."""
    return template.replace(ROBOT_FIELD, robot)


def checked_robot(msg: Groups, key: str) -> Groups:
    """``msg`` if its ``robot`` is the robot of the key it came on, else ``MessageError``: one
    robot's groups must never appear under another robot's prefix."""
    try:
        robot = check_chunk(robot_of_key(key), "robot id")
    except ValueError as exc:
        raise MessageError(f"key {key}: {exc}") from None
    if msg.robot != robot:
        raise MessageError(f"growl.groups.robot is {msg.robot[:64]!r} but the payload came on {key} (robot {robot!r})")
    return msg


def decode_payload(data: bytes, key: str) -> Groups:
    """The groups payload that arrived on ``key``; ``MessageError`` saying what is wrong (the runner's
    rejection names the key itself)."""
    try:
        msg = groups.decode(data)
    except MessageError:
        raise
    except Exception as exc:  # a decoder bug a hostile payload found rejects that payload only
        raise MessageError(f"growl.groups decoder failed ({type(exc).__name__}: {str(exc)[:200]})") from None
    return checked_robot(msg, key)


def decode_on(data: bytes, key: str) -> Groups:
    """``decode_payload`` whose ``MessageError`` starts with the key."""
    try:
        return decode_payload(data, key)
    except MessageError as exc:
        raise MessageError(f"{key}: {exc}") from None


@dataclass(frozen=True)
class RosBridgeStep:
    """``prefix``: key prefix template (``{robot}`` = the payload's robot); ``frame_names``: ROS frame
    id per payload ``frame_id`` (e.g. ``{"robot": "base_link"}``; unlisted frames keep their name)."""

    prefix: str = DEFAULT_PREFIX
    frame_names: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_prefix(self.prefix)

    def outputs(self, msg: Groups) -> list[RosOutput]:
        """The CDR samples of a decoded payload, in ``ros_samples`` order."""
        base = resolve_prefix(self.prefix, msg.robot)
        out = []
        for sample in ros_samples(msg, self.frame_names):
            key = f"{base}/{sample.topic}" if base else sample.topic
            try:
                data = serialize(sample.message, sample.typename)
            except Exception as exc:  # e.g. a value its CDR type cannot hold
                raise MessageError(f"{key}: {sample.typename} of {msg.robot} seq {msg.seq} not serialisable: {exc}") from None
            out.append(RosOutput(key, cdr_encoding(sample.typename), data))
        return out

    def __call__(self, data: bytes, key: str) -> list[RosOutput]:
        """Bytes of a groups payload that came on ``key`` -> its CDR samples."""
        return self.outputs(decode_on(data, key))
