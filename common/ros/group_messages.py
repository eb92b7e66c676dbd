"""One ``growl.groups`` payload as ROS 2 messages (pure functions, no Zenoh): what the ROS 2 output
adapter (services/ros_bridge) publishes and what a recording (services/sources) writes.

``ros_samples(groups)`` returns, in this order (``topic`` is the key suffix under the prefix,
``ros/<robot>`` by default, which zenoh-bridge-ros2dds maps to the ROS topic ``/ros/<robot>/<topic>``):

==================  =====================================  ==========================================
topic               type                                   what
==================  =====================================  ==========================================
``people/poses``    ``geometry_msgs/msg/PoseArray``        every person: floor position (z = 0) and a
                                                           yaw quaternion of ``theta`` (social costmaps)
``people/tracked``  ``growl_msgs/msg/TrackedPersonArray``  the same people with track id, velocity, age
``groups/tracked``  ``growl_msgs/msg/TrackedGroupArray``   confirmed groups, then tentative ones
                                                           (``tentative`` = true): the frame's snapshot
``humans/groups``   ``hri_msgs/msg/Group``                 one sample per confirmed group (ROS4HRI
                                                           layout); none in a frame without groups
``markers``         ``visualization_msgs/msg/MarkerArray`` people, facing arrows, group circles, ids
==================  =====================================  ==========================================

Every header: ``stamp`` = the payload's ``stamp_ns`` (capture time of the camera frame), ``frame_id``
= the payload's ``frame_id`` mapped through ``frame_names`` (e.g. ``{"robot": "base_link"}``; a
frame absent from the mapping keeps its name).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from common.messages.groups import GroupEntry, Groups
from common.messages.people import PersonEntry
from common.ros.geometry import point, pose
from common.ros.group_markers import marker_array
from common.ros.types import NS_PER_S, header, message_class, ros_duration

POSES_TOPIC = "people/poses"
TRACKED_PEOPLE_TOPIC = "people/tracked"
TRACKED_GROUPS_TOPIC = "groups/tracked"
HRI_GROUPS_TOPIC = "humans/groups"
MARKERS_TOPIC = "markers"

POSE_ARRAY = "geometry_msgs/msg/PoseArray"
TRACKED_PERSON_ARRAY = "growl_msgs/msg/TrackedPersonArray"
TRACKED_GROUP_ARRAY = "growl_msgs/msg/TrackedGroupArray"
HRI_GROUP = "hri_msgs/msg/Group"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"

# topic -> type, every key the adapter publishes (docs/PROTOCOL.md lists the same)
TOPIC_TYPES: dict[str, str] = {
    POSES_TOPIC: POSE_ARRAY,
    TRACKED_PEOPLE_TOPIC: TRACKED_PERSON_ARRAY,
    TRACKED_GROUPS_TOPIC: TRACKED_GROUP_ARRAY,
    HRI_GROUPS_TOPIC: HRI_GROUP,
    MARKERS_TOPIC: MARKER_ARRAY,
}


@dataclass(frozen=True)
class RosSample:
    """One ROS message to publish: ``topic`` is the key suffix under the prefix (e.g.
    ``"groups/tracked"``, no leading slash), ``typename`` its ROS type, ``message`` the rosbags object."""

    topic: str
    typename: str
    message: Any


def ros_frame(groups: Groups, frame_names: Mapping[str, str] | None = None) -> str:
    """The ROS frame id of the payload's coordinates: ``frame_id`` renamed by ``frame_names``."""
    names = frame_names or {}
    return str(names.get(groups.frame_id, groups.frame_id))


def person_pose(person: PersonEntry) -> Any:
    """The person's floor position (z = 0) facing ``theta``."""
    return pose(person.x, person.y, 0.0, person.theta)


def _seconds(value_s: float) -> Any:
    """``builtin_interfaces/Duration`` of a non-negative number of seconds, to the nanosecond."""
    return ros_duration(round(float(value_s) * NS_PER_S))


def tracked_person(person: PersonEntry) -> Any:
    """``growl_msgs/TrackedPerson``: velocity and age from the person's ``track`` (zero without one)."""
    track = person.track
    velocity = message_class("geometry_msgs/msg/Vector3")(
        x=0.0 if track is None else float(track.vx), y=0.0 if track is None else float(track.vy), z=0.0
    )
    return message_class("growl_msgs/msg/TrackedPerson")(
        track_id=person.id, pose=person_pose(person), velocity=velocity, age=_seconds(0.0 if track is None else track.age_s)
    )


def tracked_group(group: GroupEntry, tentative: bool) -> Any:
    """``growl_msgs/TrackedGroup``: confidence NaN when the method gives none."""
    return message_class("growl_msgs/msg/TrackedGroup")(
        group_id=group.id,
        age=_seconds(group.age_s),
        center=point(*group.center),
        member_ids=list(group.members),
        confidence=math.nan if group.confidence is None else float(group.confidence),
        tentative=bool(tentative),
    )


def ros_samples(groups: Groups, frame_names: Mapping[str, str] | None = None) -> list[RosSample]:
    """Every ROS message of one groups payload, in the order of the table above (the ``humans/groups``
    samples in the order of ``groups.groups``)."""
    stamp, frame = groups.stamp_ns, ros_frame(groups, frame_names)
    poses = message_class(POSE_ARRAY)(header=header(stamp, frame), poses=[person_pose(p) for p in groups.people])
    people = message_class(TRACKED_PERSON_ARRAY)(
        header=header(stamp, frame), seq=int(groups.seq), people=[tracked_person(p) for p in groups.people]
    )
    tracked = message_class(TRACKED_GROUP_ARRAY)(
        header=header(stamp, frame),
        seq=int(groups.seq),
        groups=[tracked_group(g, False) for g in groups.groups] + [tracked_group(g, True) for g in groups.tentative],
    )
    hri_group = message_class(HRI_GROUP)
    hri = [
        RosSample(HRI_GROUPS_TOPIC, HRI_GROUP, hri_group(header=header(stamp, frame), group_id=g.id, members=list(g.members)))
        for g in groups.groups
    ]
    return [
        RosSample(POSES_TOPIC, POSE_ARRAY, poses),
        RosSample(TRACKED_PEOPLE_TOPIC, TRACKED_PERSON_ARRAY, people),
        RosSample(TRACKED_GROUPS_TOPIC, TRACKED_GROUP_ARRAY, tracked),
        *hri,
        RosSample(MARKERS_TOPIC, MARKER_ARRAY, marker_array(groups, frame)),
    ]
